"""The page of `visreuse compare RUN_A RUN_B`: the triage cards (sections/triage.py) of RUN_B's
regressions against RUN_A, for any two runs of the store, in a folder of its own (index.html,
images/, assets/), like the report and working offline."""

from __future__ import annotations

import os
import shutil
from dataclasses import asdict
from pathlib import Path

import jinja2

from pipeline.batch.nightly import Regression, Thresholds

from .sections import triage

HERE = Path(__file__).resolve().parent


def default_out(store_path: str | Path, before: int, after: int) -> Path:
    return Path(store_path).parent / "reports" / f"compare-{before}-{after}"


def build_compare_page(
    store,
    before: int,
    after: int,
    regressions: list[Regression],
    out: str | Path,
    thresholds: Thresholds,
    same_spec: bool = True,
) -> Path:
    """-> the path of index.html. `store` is open; `regressions` are RUN_B's against RUN_A (by
    `thresholds`); same_spec: whether both ran one spec (else the page says only shared jobs count)."""
    out = Path(out)
    (out / "images").mkdir(parents=True, exist_ok=True)
    shutil.copytree(HERE / "assets", out / "assets", dirs_exist_ok=True)

    def path(sub: str, name: str) -> tuple[Path, str]:
        return out / sub / name, f"{sub}/{name}"

    data = triage.cards(store, after, before, regressions, path)
    runs = []
    for rid in (before, after):
        run = store.run(rid)
        report = Path(store.path).parent / "reports" / f"run-{rid}" / "index.html"
        run["report"] = Path(os.path.relpath(report, out)).as_posix() if report.is_file() else None
        runs.append(run)
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(HERE / "templates"),
        autoescape=jinja2.select_autoescape(["html"]),
        undefined=jinja2.ChainableUndefined,
    )
    html = env.get_template("triage_page.html").render(
        before=runs[0],
        after=runs[1],
        triage=data,
        same_spec=same_spec,
        thresholds=asdict(thresholds),
    )
    index = out / "index.html"
    index.write_text(html)
    return index
