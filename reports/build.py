"""Build the report folder for one run from the store: index.html + images/ plots/ assets/."""

from __future__ import annotations

import shutil
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import jinja2

from pipeline.console import progress
from pipeline.store import Store

from .context import ReportContext
from .sections import findings, overview, plots, preview, scene, sweep, talk_table, time_and_fireflies, trends, triage

HERE = Path(__file__).resolve().parent
SECTIONS = {
    "triage": triage,
    "overview": overview,
    "findings": findings,
    "scenes": scene,
    "plots": plots,
    "sweep": sweep,
    "talk_table": talk_table,
    "time_and_fireflies": time_and_fireflies,
    "trends": trends,
    "preview": preview,
}


def default_out(store_path: str | Path, run_id: int) -> Path:
    return Path(store_path).parent / "reports" / f"run-{run_id}"


def build_report(
    store_path: str | Path,
    run_id: int | None = None,
    out: str | Path | None = None,
    sections: tuple[str, ...] | None = None,
) -> Path:
    """-> the path of index.html. `sections` limits which sections are computed (tests)."""
    with Store(store_path) as store:
        run_id = run_id or store.latest_run()
        if run_id is None:
            raise KeyError(f"{store_path}: no runs in the store")
        out = Path(out) if out else default_out(store_path, run_id)
        out.mkdir(parents=True, exist_ok=True)
        shutil.copytree(HERE / "assets", out / "assets", dirs_exist_ok=True)
        ctx = ReportContext.open(store, run_id, out)
        data: dict[str, Any] = {}
        wanted = [name for name in SECTIONS if sections is None or name in sections]
        bar = progress(len(SECTIONS), "report", "section")
        # The previews render in a subprocess of their own (pyvista): it runs beside the other
        # sections (this process's one busy core) instead of after them.
        with ThreadPoolExecutor(1, thread_name_prefix="preview") as pool:
            previews = pool.submit(preview.build, ctx) if "preview" in wanted else None
            for name, module in SECTIONS.items():
                bar and bar.set_postfix_str(name)
                if name not in wanted:
                    data[name] = {}
                elif module is preview and previews is not None:
                    data[name] = previews.result()
                else:
                    data[name] = module.build(ctx)
                bar and bar.update()
        bar and bar.close()
        env = jinja2.Environment(
            loader=jinja2.FileSystemLoader(HERE / "templates"),
            autoescape=jinja2.select_autoescape(["html"]),
            undefined=jinja2.ChainableUndefined,
        )
        html = env.get_template("report.html").render(run=ctx.run, **data)
    index = out / "index.html"
    index.write_text(html)
    return index
