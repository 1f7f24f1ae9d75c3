"""Benchmark (not a test): a frame's CPU ms per pass (render.json timings[].cpu_ms, frames after
the first) of Embree and of one or more Vulkan binaries on lavapipe (ray query on the set-up's
Mesa 25 lavapipe; with --bvh-compute also the shader BVH on the system's driver, which is what
the default batch runs on Debian 12), over several scenes and methods, interleaved per round (Embree, Vulkan A, Vulkan B, ..., then reversed), so
that the load of a shared machine falls on all alike. Per scene, method and backend: the median
over rounds of the job's per-frame median, per pass, and the median of the per-round ratios of
the frame's total to Embree's. The 1-minute load average is printed at the start and the end.

    .venv/bin/python bench/vulkan_frame_scenes.py [--scenes petit_coin,cornell] [--methods tokuyoshi2024]
        [--resolution 320x180] [--frames 4] [--rounds 3] [--embree BIN] [--bvh-compute]
        VULKAN_BIN [VULKAN_BIN ...]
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

PASSES = ("gbuffer", "initial", "temporal", "spatial", "shade", "total")


def frame_cpu_ms(cmd: list[str], env: dict, scene: Path, method: str, frames: int, out: Path) -> dict[str, float]:
    full = [*cmd, "--scene", str(scene), "--method", method, "--out", str(out), "--frames", str(frames), "--seed", "1"]
    subprocess.run(full, check=True, capture_output=True, env={**os.environ, **env})
    timings = json.loads((out / "render.json").read_text())["timings"][1:]
    return {p: statistics.median(t["cpu_ms"].get(p, 0.0) for t in timings) for p in PASSES}


def backends(embree: str, vulkans: list[str], bvh_compute: bool) -> list[tuple[str, list[str], dict]]:
    out = [("embree", [embree], {"OMP_WAIT_POLICY": "passive"})]
    rq = {"VK_ICD_FILENAMES": str(RAY_QUERY_LAVAPIPE_ICD)}
    out += [(f"vulkan rq {i}", [v, "--traversal", "ray-query"], rq) for i, v in enumerate(vulkans)]
    if bvh_compute:  # the system's driver (Debian 12's lavapipe has no ray query): the default batch's
        out += [(f"vulkan bvh {i}", [v, "--traversal", "bvh-compute"], {}) for i, v in enumerate(vulkans)]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("vulkan", nargs="+")
    ap.add_argument("--embree", default=str(ROOT / "build/embree/visreuse-embree"))
    ap.add_argument("--scenes", default="petit_coin")
    ap.add_argument("--methods", default="tokuyoshi2024")
    ap.add_argument("--resolution", default="320x180")
    ap.add_argument("--frames", type=int, default=4)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument(
        "--bvh-compute",
        action="store_true",
        help="also each Vulkan binary's bvh-compute traversal on the system's driver",
    )
    args = ap.parse_args()
    width, height = (int(v) for v in args.resolution.split("x"))
    variants = backends(args.embree, args.vulkan, args.bvh_compute)
    print(f"load at start: {os.getloadavg()[0]:.2f}", flush=True)
    got: dict[tuple[str, str, str], list[dict[str, float]]] = {}
    with tempfile.TemporaryDirectory(prefix="vk-frame-scenes-") as tmp:
        for scene_id in args.scenes.split(","):
            scene = Path(tmp) / scene_id
            interchange.write(load_scene(str(resolve(scene_id)), resolution=(width, height)), scene)
            for r in range(args.rounds):
                for method in args.methods.split(","):
                    for label, cmd, env in variants if r % 2 == 0 else variants[::-1]:
                        out = Path(tmp) / f"{scene_id}-{method}-{r}-{label.replace(' ', '-')}"
                        row = frame_cpu_ms(cmd, env, scene, method, args.frames, out)
                        got.setdefault((scene_id, method, label), []).append(row)
    print(f"load at end: {os.getloadavg()[0]:.2f}")
    print(f"{args.resolution}, {args.frames} frames, {args.rounds} rounds; CPU ms a frame (medians)")
    print("| scene | method | backend | " + " | ".join(PASSES) + " | total / Embree's |")
    print("|---|---|---|" + "---|" * (len(PASSES) + 1))
    for (scene_id, method, label), rows in got.items():
        base = got[(scene_id, method, "embree")]
        ratio = statistics.median(x["total"] / b["total"] for x, b in zip(rows, base))
        cells = " | ".join(f"{statistics.median(x[p] for x in rows):.1f}" for p in PASSES)
        print(f"| {scene_id} | {method} | {label} | {cells} | {ratio:.2f} |")


if __name__ == "__main__":
    main()
