"""Benchmark (not a test): the Vulkan backend's two traversals on one device, A B A B in one
run: the host BVH walked in the shaders (bvh-compute) against VK_KHR_ray_query (ray-query).
Per pass GPU ms (timestamp queries), the frame's shadow rays traced bare (--raw-ray-baseline)
and the ratio ray-query / bvh-compute. Medians over the frames after the first two (lavapipe
compiles shaders lazily) and over the rounds.

    .venv/bin/python bench/vulkan_traversal.py [--scene petit_coin] [--resolution 320x180]
        [--frames 6] [--rounds 3] [--method tokuyoshi2024 ...]

The device is the first one the loader lists; without a GPU, point VK_ICD_FILENAMES at the
set-up's ray-query lavapipe (renderers.vulkan.plugin.RAY_QUERY_LAVAPIPE_ICD, the default here
when no ICD is set): Debian's own lavapipe has no ray query.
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

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from core import interchange  # noqa: E402
from pipeline.scenes_index import resolve  # noqa: E402
from pipeline.usd.loader import load_scene  # noqa: E402
from renderers.registry import get  # noqa: E402
from renderers.vulkan.plugin import RAY_QUERY_LAVAPIPE_ICD  # noqa: E402

TRAVERSALS = ("bvh-compute", "ray-query")
PASSES = ("gbuffer", "initial", "temporal", "spatial", "shade", "reference", "accel", "total")


def render(exe: str, scene: Path, method: str, traversal: str, frames: int, out: Path, env: dict) -> list[dict]:
    cmd = [
        exe,
        "--scene",
        str(scene),
        "--method",
        method,
        "--out",
        str(out),
        "--seed",
        "1",
        "--traversal",
        traversal,
        "--raw-ray-baseline",
        "--frames",
        str(frames if method != "reference" else 3),
        "--spp",
        "16",
    ]
    p = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if p.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)}: {p.stderr.strip()}")
    record = json.loads((out / "render.json").read_text())
    return record, record["timings"][2:]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scene", default="petit_coin")
    ap.add_argument("--resolution", default="320x180")
    ap.add_argument("--frames", type=int, default=6)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--method", nargs="+", default=["tokuyoshi2024", "reference"])
    args = ap.parse_args()
    env = dict(os.environ)
    if not env.get("VK_ICD_FILENAMES") and RAY_QUERY_LAVAPIPE_ICD.exists():
        env["VK_ICD_FILENAMES"] = str(RAY_QUERY_LAVAPIPE_ICD)
    exe = str(get("vulkan").binary())
    w, h = (int(v) for v in args.resolution.split("x"))
    with tempfile.TemporaryDirectory() as tmp:
        scene = Path(tmp) / "scene"
        interchange.write(load_scene(resolve(args.scene), resolution=(w, h)), scene)
        device = None
        rows = {}
        for method in args.method:
            per = {t: [] for t in TRAVERSALS}
            for r in range(args.rounds):  # A B A B: drift on a shared machine hits both alike
                for t in TRAVERSALS:
                    record, steady = render(exe, scene, method, t, args.frames, Path(tmp) / f"{method}-{t}-{r}", env)
                    device = device or f"{record['device']} ({record['driver']['info']})"
                    per[t] += steady
            rows[method] = per
        print(
            f"device: {device}; {args.scene} {w}x{h}, {args.frames} frames x {args.rounds} rounds, "
            f"medians over frames 2..; GPU ms per pass"
        )
        header = (
            "| method | traversal | " + " | ".join(PASSES) + " | rays/px | raw-ray ms | Mrays/s (raw) | total / raw |"
        )
        print(header)
        print("|" + "---|" * (header.count("|") - 1))
        for method, per in rows.items():
            med = {t: {p: statistics.median(x["ms"].get(p, 0.0) for x in per[t]) for p in PASSES} for t in TRAVERSALS}
            for t in TRAVERSALS:
                raw = statistics.median(x["raw_ray_ms"] for x in per[t])
                rays = statistics.median(x["shadow_rays"] for x in per[t])
                rpp = statistics.median(x["rays_per_pixel"] for x in per[t])
                cells = " | ".join(f"{med[t][p]:.2f}" for p in PASSES)
                print(
                    f"| {method} | {t} | {cells} | {rpp:.2f} | {raw:.2f} | {rays / raw / 1e3:.2f} | "
                    f"{med[t]['total'] / raw:.1f} |"
                )
            ratio = " | ".join(
                f"{med['ray-query'][p] / med['bvh-compute'][p]:.2f}" if med["bvh-compute"][p] > 0 else "–"
                for p in PASSES
            )
            raw_ratio = statistics.median(x["raw_ray_ms"] for x in per["ray-query"]) / statistics.median(
                x["raw_ray_ms"] for x in per["bvh-compute"]
            )
            print(f"| {method} | ray-query / bvh-compute | {ratio} | | {raw_ratio:.2f} | | |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
