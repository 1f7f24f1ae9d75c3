"""Where a job's recording goes: each step of job_files.record (and the shared block's copy
that follows it) timed apart on copies of a finished batch's job folders.

    PYTHONPATH=$PWD .venv/bin/python bench/recording_parts.py BATCH_OUT [JOBS]

Prints CPU and wall ms a job for each step."""

from __future__ import annotations

import json
import random
import shutil
import sys
import tempfile
import time
from pathlib import Path

from core.exr import read_exr
from pipeline.batch import frame_transfer, job_files
from pipeline.batch.manifest import pixel_hash
from renderers.base import RenderResult


def _one_job(src: Path, d: Path, final: Path, timed) -> None:
    shutil.copytree(src, d)
    (d / job_files.MARKER).unlink()
    result = timed("render.json read", lambda: RenderResult.load(d))
    timed("render.json rewritten", lambda: (d / "render.json").write_text(json.dumps(result.record, indent=1)))
    timed("file sizes", lambda: {p.name: p.stat().st_size for p in sorted(d.iterdir()) if p.is_file()})
    frames = timed("frames decoded", lambda: [read_exr(f) for f in result.frames])
    timed("pixel hashes", lambda: [pixel_hash(f.rgb) for f in frames])
    shared = timed("shared block copy in", lambda: frame_transfer.share(frames))
    if shared is not None:
        timed("shared block copy out", lambda: frame_transfer.take(shared))
    timed("job_files.record whole", lambda: job_files.record(d, "key"))
    timed("move into place", lambda: job_files.install(d, final))


def main(batch_out: str, jobs: str = "40") -> None:
    folders = [p for p in Path(batch_out, "jobs").iterdir() if p.is_dir() and not p.name.startswith(".")]
    picked = random.Random(1).sample(sorted(folders), int(jobs))
    spent: dict[str, list[float]] = {}

    def timed(step: str, fn):
        cpu, wall = time.process_time(), time.perf_counter()
        value = fn()
        total = spent.setdefault(step, [0.0, 0.0])
        total[0] += time.process_time() - cpu
        total[1] += time.perf_counter() - wall
        return value

    with tempfile.TemporaryDirectory(prefix="recording-parts-") as tmp:
        for i, src in enumerate(picked):
            _one_job(src, Path(tmp) / f"job{i}", Path(tmp) / f"final{i}", timed)
    n = len(picked)
    for step, (cpu, wall) in spent.items():
        print(f"{step:24s} CPU {cpu / n * 1e3:7.2f} ms a job, wall {wall / n * 1e3:7.2f}")


if __name__ == "__main__":
    main(*sys.argv[1:])
