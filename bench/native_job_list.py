"""Benchmark (not a test): what a native binary's job (Vulkan's or Embree's) pays outside its
frames when a batch worker renders many jobs of one scene in one process (`visreuse-vulkan
--scene DIR --jobs FILE`, as renderers/native.py runs it; `--traversal` goes to Vulkan binaries
only). Binaries run in turn (A B A B ...) on the same job list, so the
load of a shared machine falls on all alike; per binary the medians over rounds of the process's
CPU and wall seconds a job, the frames' CPU a job (render.json timings[].cpu_ms, lavapipe) and
the rest ("outside the frames": device and pipeline creation, buffers, EXR writes, teardown),
with the rounds' range. The 1-minute load average is printed at the start and the end.

    .venv/bin/python bench/native_job_list.py [--scene petit_coin] [--resolution 320x180]
        [--frames 4] [--seeds 2] [--methods restir,...] [--rounds 3] [--traversal bvh-compute]
        BINARY [BINARY ...]
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from core import interchange  # noqa: E402
from pipeline.scenes_index import resolve  # noqa: E402
from pipeline.usd.loader import load_scene  # noqa: E402
from renderers.vulkan.plugin import RAY_QUERY_LAVAPIPE_ICD  # noqa: E402

METHODS = "restir,bitterli2020,wyman2021,tokuyoshi2024,tokuyoshi2024+bitterli2020,tokuyoshi2024-rgb"


def job_list(methods: list[str], seeds: int, frames: int, out: Path) -> list[dict]:
    return [
        {"id": f"{m}-{s}", "method": m, "seed": s, "frames": frames, "out": str(out / f"{m}-{s}")}
        for s in range(seeds)
        for m in methods
    ]


@functools.cache
def is_vulkan(binary: str) -> bool:
    """The Vulkan binary says so in its --version (the Embree one names Embree)."""
    return "Vulkan" in subprocess.run([binary, "--version"], capture_output=True, text=True).stdout


def run_list(binary: str, scene: Path, jobs: list[dict], traversal: str, work: Path) -> dict:
    """One process over the list: its CPU and wall seconds, and the frames' CPU seconds."""
    list_file = work / "jobs.json"
    list_file.write_text(json.dumps(jobs))
    env = dict(os.environ)
    vulkan = is_vulkan(binary)
    if vulkan and traversal == "ray-query":
        env["VK_ICD_FILENAMES"] = str(RAY_QUERY_LAVAPIPE_ICD)
    cmd = [binary, "--scene", str(scene), "--jobs", str(list_file), *(["--traversal", traversal] if vulkan else [])]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    frames_cpu = 0.0
    for job in jobs:
        record = json.loads((Path(job["out"]) / "render.json").read_text())
        frames_cpu += sum(t["cpu_ms"]["total"] for t in record["timings"]) / 1e3
    return {"cpu": cpu, "wall": wall, "frames_cpu": frames_cpu}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("binaries", nargs="+")
    ap.add_argument("--scene", default="petit_coin")
    ap.add_argument("--resolution", default="320x180")
    ap.add_argument("--frames", type=int, default=4)
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--methods", default=METHODS)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--traversal", default="bvh-compute", choices=["bvh-compute", "ray-query"])
    args = ap.parse_args()
    width, height = (int(v) for v in args.resolution.split("x"))
    print(f"load at start: {os.getloadavg()[0]:.2f}")
    results: dict[str, list[dict]] = {b: [] for b in args.binaries}
    with tempfile.TemporaryDirectory(prefix="native-job-list-") as tmp:
        work = Path(tmp)
        scene = work / "scene"
        interchange.write(load_scene(str(resolve(args.scene)), resolution=(width, height)), scene)
        jobs = job_list(args.methods.split(","), args.seeds, args.frames, work / "out")
        for _ in range(args.rounds):
            for b in args.binaries:
                results[b].append(run_list(b, scene, jobs, args.traversal, work))
    print(f"load at end: {os.getloadavg()[0]:.2f}")
    n = len(jobs)
    print(f"{n} jobs a process, {args.frames} frames a job, {args.resolution}, {args.traversal}, {args.rounds} rounds")
    print("| binary | CPU s / job | wall s / job | frames CPU s / job | outside the frames CPU s / job |")
    print("|---|---|---|---|---|")
    for b, runs in results.items():

        def cell(values: list[float]) -> str:
            return f"{statistics.median(values) / n:.3f} ({min(values) / n:.3f}-{max(values) / n:.3f})"

        outside = [r["cpu"] - r["frames_cpu"] for r in runs]
        cols = [cell([r["cpu"] for r in runs]), cell([r["wall"] for r in runs]), cell([r["frames_cpu"] for r in runs])]
        print(f"| {b} | " + " | ".join([*cols, cell(outside)]) + " |")


if __name__ == "__main__":
    main()
