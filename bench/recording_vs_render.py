"""Does the worker's recording (a finished job's frames decoded and hashed) inflate the frame
timings when it runs while the native binary renders the next job? One chunk (up to 24) of a
scene's method jobs on one backend through executor.run_chunk, from an empty folder each time:
A = each job recorded as the binary reports it (c4d5499's run_chunk: the binary renders on
beside the recording), B = recorded once the job list is done (executor._rendered). Interleaved
A B, the sums of the frames' render.json ms and the chunk's wall time, medians printed.

    PYTHONPATH=$PWD .venv/bin/python bench/recording_vs_render.py SCENES_FOLDER SCENE ROUNDS [BACKEND]

SCENES_FOLDER: a batch's OUT/scenes (its interchanges, copied into each run's folder)."""

from __future__ import annotations

import dataclasses
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

from pipeline.batch import executor
from pipeline.batch import spec as spec_mod
from pipeline.batch.jobs import expand
from renderers import registry


def _as_reported(renderer, jobs):
    return renderer.render_many(jobs)


def one_chunk(spec, scenes: Path, backend: str, deferred: bool) -> tuple[float, float, float]:
    """(frame ms summed, recording s, chunk wall s) of one fresh chunk."""
    with tempfile.TemporaryDirectory(prefix="recording-vs-render-") as tmp:
        out = Path(tmp)
        shutil.copytree(scenes, out / "scenes")
        jobs, _ = expand(spec, out)
        chunk = [p for p in jobs if p.job.backend == backend and not p.is_reference and not p.skip]
        rendered = executor._rendered
        executor._rendered = rendered if deferred else _as_reported
        try:
            start = time.perf_counter()
            outcomes = executor.run_chunk(chunk[: executor.CHUNK_JOBS], registry.get)
            wall = time.perf_counter() - start
        finally:
            executor._rendered = rendered
    assert all(o.status == "ok" for o in outcomes), [o.reason for o in outcomes if o.status != "ok"]
    ms = sum(t["ms"]["total"] for o in outcomes for t in o.record["timings"])
    return ms, sum(o.recording_seconds for o in outcomes), wall


def main(scenes: str, scene: str, rounds: str, backend: str = "embree") -> None:
    spec = dataclasses.replace(spec_mod.load(), scenes=[scene])
    got: dict[str, list[tuple[float, float, float]]] = {"A": [], "B": []}
    for r in range(int(rounds)):
        for mode in "AB":
            got[mode].append(one_chunk(spec, Path(scenes), backend, deferred=mode == "B"))
            ms, rec, wall = got[mode][-1]
            print(f"{mode}{r}: frame ms {ms:8.1f}, recording {rec:5.2f} s, chunk wall {wall:6.2f} s", flush=True)
    for mode, runs in got.items():
        print(
            f"{mode}: median frame ms {statistics.median(x[0] for x in runs):.1f}, "
            f"median chunk wall {statistics.median(x[2] for x in runs):.2f} s"
        )


if __name__ == "__main__":
    main(*sys.argv[1:])
