"""Benchmark (not a test): one Vulkan pass's CPU ms on lavapipe (render.json timings[].cpu_ms)
for several visreuse-vulkan binaries on the same job, A B C ... then ... C B A, on both
traversals, so that the load of a shared machine falls on all alike. Per traversal and binary:
the median over rounds of the job's per-frame median (frames after the first), its range, and
the median of the per-round ratios to the first binary. The 1-minute load average is printed at
the start and the end.

    .venv/bin/python bench/vulkan_pass_ab.py [--scene petit_coin] [--resolution 320x180]
        [--method tokuyoshi2024] [--frames 5] [--rounds 4] [--passes spatial,total] BINARY [BINARY ...]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from core import interchange  # noqa: E402
from pipeline.scenes_index import resolve  # noqa: E402
from pipeline.usd.loader import load_scene  # noqa: E402
from renderers.vulkan.plugin import RAY_QUERY_LAVAPIPE_ICD  # noqa: E402

TRAVERSALS = ("ray-query", "bvh-compute")


def pass_cpu_ms(binary: str, traversal: str, scene: Path, args, out: Path, passes: list[str]) -> dict[str, float]:
    env = dict(os.environ)
    if traversal == "ray-query":
        env["VK_ICD_FILENAMES"] = str(RAY_QUERY_LAVAPIPE_ICD)
    cmd = [binary, "--scene", str(scene), "--method", args.method, "--out", str(out), "--frames", str(args.frames)]
    subprocess.run([*cmd, "--traversal", traversal], check=True, env=env, stdout=subprocess.DEVNULL)
    timings = json.loads((out / "render.json").read_text())["timings"][1:]
    return {p: statistics.median(t["cpu_ms"][p] for t in timings) for p in passes}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("binaries", nargs="+")
    ap.add_argument("--scene", default="petit_coin")
    ap.add_argument("--resolution", default="320x180")
    ap.add_argument("--method", default="tokuyoshi2024")
    ap.add_argument("--frames", type=int, default=5)
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--passes", default="spatial,total")
    args = ap.parse_args()
    passes = args.passes.split(",")
    width, height = (int(v) for v in args.resolution.split("x"))
    print(f"load at start: {os.getloadavg()[0]:.2f}")
    got: dict[tuple[str, str], list[dict[str, float]]] = {(t, b): [] for t in TRAVERSALS for b in args.binaries}
    with tempfile.TemporaryDirectory(prefix="vk-pass-ab-") as tmp:
        scene = Path(tmp) / "scene"
        interchange.write(load_scene(str(resolve(args.scene)), resolution=(width, height)), scene)
        for r in range(args.rounds):
            for traversal in TRAVERSALS:
                for i, b in enumerate(args.binaries if r % 2 == 0 else args.binaries[::-1]):
                    out = Path(tmp) / f"{r}-{traversal}-{i}"
                    got[(traversal, b)].append(pass_cpu_ms(b, traversal, scene, args, out, passes))
    print(f"load at end: {os.getloadavg()[0]:.2f}")
    print(f"{args.scene} {args.resolution} {args.method}, {args.frames} frames, {args.rounds} rounds; CPU ms")
    print("| traversal | pass | binary | median | range | ratio to the first |")
    print("|---|---|---|---|---|---|")
    for traversal in TRAVERSALS:
        for p in passes:
            base = [run[p] for run in got[(traversal, args.binaries[0])]]
            for b in args.binaries:
                v = [run[p] for run in got[(traversal, b)]]
                ratio = statistics.median(x / y for x, y in zip(v, base))
                cells = f"{statistics.median(v):.1f} | {min(v):.1f}-{max(v):.1f} | {ratio:.3f}"
                print(f"| {traversal} | {p} | {b} | {cells} |")


if __name__ == "__main__":
    main()
