"""The sweep report of `visreuse sweep`: one page over several runs of the store (one run per
resolution), the sweep section only, plus sweep.csv with one row per setting and sweep.md with the tables."""

from __future__ import annotations

import shutil
from pathlib import Path

import jinja2
import pandas as pd

from pipeline.store import Store

from .context import ReportContext
from .sections import sweep

HERE = Path(__file__).resolve().parent


def build_sweep_page(
    store_path: str | Path, run_ids: list[int], out: str | Path, timing_runs: list[list[int]] | None = None
) -> Path:
    """timing_runs[i]: every run whose timings count for run_ids[i] (its interleaved repeats,
    itself included); default: each run alone."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    shutil.copytree(HERE / "assets", out / "assets", dirs_exist_ok=True)
    timing_runs = timing_runs or [[r] for r in run_ids]
    with Store(store_path) as store:
        ctxs = [ReportContext.open(store, run_id, out) for run_id in run_ids]
        parts = []
        for ctx, runs in zip(ctxs, timing_runs):
            timings = pd.concat([store.timings(r) for r in runs], ignore_index=True)
            jobs = pd.concat([store.jobs(r) for r in runs], ignore_index=True)
            parts.append(sweep.with_intervals(sweep.run_rows(ctx), timings, jobs))
        rows = pd.concat(parts, ignore_index=True)
    rows.to_csv(out / "sweep.csv", index=False)
    groups = sweep.analyse_all(rows, lambda name: ctxs[0].path("plots", name)) if not rows.empty else []
    (out / "sweep.md").write_text(sweep.markdown(groups))
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(HERE / "templates"),
        autoescape=jinja2.select_autoescape(["html"]),
        undefined=jinja2.ChainableUndefined,
    )
    html = env.get_template("sweep_page.html").render(runs=run_ids, sweep={"groups": groups})
    index = out / "index.html"
    index.write_text(html)
    return index
