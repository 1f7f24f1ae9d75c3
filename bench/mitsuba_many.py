"""Benchmark (not a test): the Mitsuba backend's jobs of one scene rendered one process each
(`python -m pipeline.cli render`, what a process per job costs: Python, Mitsuba and Dr.Jit
start-up, the scene load, the BVH and the kernels) against one render_many call in one process
(set up once). Reports wall seconds and the sum of the jobs' render.json frame ms.

    .venv/bin/python bench/mitsuba_many.py [--scene cornell] [--resolution 64x48] [--frames 3]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from core.params import METHODS
from pipeline.job_scene import attach_interchange
from pipeline.scenes_index import resolve
from renderers.base import Job
from renderers.registry import get


def frame_ms(out: Path) -> float:
    record = json.loads((out / "render.json").read_text())
    return sum(t["ms"]["total"] for t in record["timings"])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scene", default="cornell")
    ap.add_argument("--resolution", default="64x48")
    ap.add_argument("--frames", type=int, default=3)
    args = ap.parse_args()
    res = tuple(int(v) for v in args.resolution.split("x"))
    methods = [m for m in METHODS if m != "reference"]
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        t0 = time.perf_counter()
        for m in methods:
            subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "pipeline.cli",
                    "render",
                    args.scene,
                    "--backend",
                    "mitsuba",
                    "--method",
                    m,
                    "--out",
                    str(root / f"one-{m}"),
                    "--frames",
                    str(args.frames),
                    "--resolution",
                    args.resolution,
                    "--seed",
                    "1",
                ],
                check=True,
                capture_output=True,
            )
        separate = time.perf_counter() - t0
        separate_ms = sum(frame_ms(root / f"one-{m}") for m in methods)
        jobs = [
            attach_interchange(
                Job(
                    scene=str(resolve(args.scene)),
                    backend="mitsuba",
                    method=m,
                    out=str(root / f"many-{m}"),
                    seed=1,
                    frames=args.frames,
                    resolution=res,
                )
            )
            for m in methods
        ]
        t0 = time.perf_counter()
        failed = [j.method for j, r in get("mitsuba").render_many(jobs) if isinstance(r, Exception)]
        many = time.perf_counter() - t0
        many_ms = sum(frame_ms(root / f"many-{m}") for m in methods)
    print(f"{len(methods)} jobs, {args.scene} {args.resolution}, {args.frames} frames each; failed: {failed or 'none'}")
    print("| how | wall s | frames' ms (render.json) |\n|---|---|---|")
    print(f"| a process per job | {separate:.1f} | {separate_ms:.0f} |")
    print(f"| one render_many in one process (Mitsuba and Dr.Jit set-up included) | {many:.1f} | {many_ms:.0f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
