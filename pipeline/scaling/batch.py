"""The `batch` suite of `visreuse bench`: the batch runner's throughput per backend. Each
backend's part of a batch spec (default: bench/batch_spec.toml, a fixed subset of the default
batch) runs from an empty results folder, the backends interleaved over the repeats (A B A B ...).
Per run: jobs a minute of wall time, the render share (render time / wall time) and the overhead
share (1 - render share), where render time is the sum of every job's frame timings (render.json)
and wall time is run_batch's (planning, rendering, scoring and the manifest; not the HTML
report), and the rest split into run_batch's phases (pipeline/batch/phases.py): planning, job
recording, renderer start-up and output, workers and store, scoring."""

from __future__ import annotations

import dataclasses
import shutil
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

from core.provenance import ROOT
from pipeline.analysis.timing import interleaved, median_interval

DEFAULT_SPEC = ROOT / "bench" / "batch_spec.toml"
# The overhead's parts (row column -> run_batch phase): what is left besides the renders.
PHASE_COLUMNS = (
    ("plan", "plan"),
    ("recording", "job recording"),
    ("startup", "renderer start-up and output"),
    ("workers", "workers and store"),
    ("score", "score"),
    ("stage_two", "stage two"),
    ("manifest", "manifest"),
)


def run_batch_suite(
    spec_path: str | Path, backends: list[str], repeats: int, work: Path | None = None
) -> Iterator[dict]:
    """One row per (repeat, backend), as measured."""
    from pipeline.batch import spec as spec_mod
    from pipeline.batch.run import run_batch

    spec = spec_mod.load(str(spec_path))
    for r, backend in interleaved(backends, repeats):
        one = dataclasses.replace(spec, backends=[backend])
        out = Path(tempfile.mkdtemp(prefix=f"visreuse-bench-batch-{backend}-", dir=work))
        try:
            start = time.perf_counter()
            summary = run_batch(one, out / "s.sqlite", out, progress=False)
            wall = time.perf_counter() - start
        finally:
            shutil.rmtree(out, ignore_errors=True)
        jobs = summary.counts["ok"] - summary.counts["cached"]
        render = summary.phases.get("in the renderer", 0.0)  # every rendered job's frame timings
        w, h = spec.resolution or (0, 0)
        yield {
            "suite": "batch",
            "x": jobs,
            "scene": Path(str(spec_path)).name,
            "backend": backend,
            "repeat": r,
            "width": w,
            "height": h,
            "jobs": jobs,
            "failed": summary.counts["failed"],
            "wall_s": wall,
            "render_s": render,
            "jobs_per_minute": 60 * jobs / wall,
            "overhead_share": 1 - render / wall,
            **{f"{column}_s": summary.phases.get(phase, 0.0) for column, phase in PHASE_COLUMNS},
        }


def aggregate(rows: list[dict]) -> list[dict]:
    """One row per backend: medians over the repeats, each with its 95% interval."""
    by_backend: dict[str, list[dict]] = {}
    for row in rows:
        by_backend.setdefault(row["backend"], []).append(row)
    out = []
    for group in by_backend.values():
        row = {k: v for k, v in group[0].items() if k not in ("repeat",)}
        for name in ("wall_s", "render_s", "jobs_per_minute", "overhead_share"):
            iv = median_interval(g[name] for g in group)
            row[name], row[f"{name}_lo"], row[f"{name}_hi"] = iv.median, iv.lo, iv.hi
            if name == "wall_s":
                row["noisy"] = iv.noisy
        for column, _ in PHASE_COLUMNS:
            row[f"{column}_s"] = median_interval(g[f"{column}_s"] for g in group).median
        row.update(repeats=len(group), ms_frame=float("nan"))
        out.append(row)
    return out
