"""Benchmark (not a test): the Vulkan backend's frame on lavapipe against the Embree backend's
on the same job, interleaved (Embree, Vulkan bvh-compute, Vulkan ray-query, repeat) so that the
load of a shared machine falls on all alike. Per backend: the medians over repeats of the
frame's own timings (frames after the first; GPU timestamps for Vulkan), of the process's wall
time a frame, and of the host-side share (wall a frame minus the timed frame), and the ratio to
Embree per repeat, then its median. Where the binaries record CPU time (timings[].cpu_ms: Embree,
and Vulkan on a CPU device such as lavapipe, whose passes run on the process's threads), also
the frame's CPU ms of all threads and its ratio to Embree's: what the load of a shared machine
does not inflate. The 1-minute load average is printed at the start and the end.

    .venv/bin/python bench/vulkan_vs_embree.py [--scene petit_coin] [--resolution 320x180]
        [--method tokuyoshi2024] [--frames 4] [--repeats 3] [--before-embree OLD] [--before-vulkan OLD]

--before-embree / --before-vulkan add older binaries as variants of their own in the same
rounds ("embree (before)", "vulkan ... (before)"), so a change is measured under the same load;
the ratios stay against the current Embree binary.
"""

from __future__ import annotations

import argparse
import json
import os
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

PASSES = ("gbuffer", "initial", "temporal", "spatial", "shade", "total")


def backend_variants(embree: str, vulkan: str, suffix: str = "") -> list[tuple[str, list[str], dict]]:
    out = [
        ("embree" + suffix, [embree], {"OMP_WAIT_POLICY": "passive"}),
        ("vulkan bvh-compute" + suffix, [vulkan, "--traversal", "bvh-compute"], {}),
    ]
    if RAY_QUERY_LAVAPIPE_ICD.exists():
        out.append(
            (
                "vulkan ray-query" + suffix,
                [vulkan, "--traversal", "ray-query"],
                {"VK_ICD_FILENAMES": str(RAY_QUERY_LAVAPIPE_ICD)},
            )
        )
    return out


def variants(before_embree: str | None = None, before_vulkan: str | None = None) -> list[tuple[str, list[str], dict]]:
    embree = os.environ.get("VISREUSE_EMBREE_BIN", str(ROOT / "build/embree/visreuse-embree"))
    vulkan = os.environ.get("VISREUSE_VULKAN_BIN", str(ROOT / "build/vulkan/visreuse-vulkan"))
    out = backend_variants(embree, vulkan)
    before = backend_variants(before_embree or embree, before_vulkan or vulkan, " (before)")
    if before_embree:
        out.append(before[0])
    if before_vulkan:
        out.extend(before[1:])
    return out


def run_once(cmd: list[str], env: dict, scene_dir: Path, method: str, frames: int, out: Path) -> dict:
    full = cmd + [
        "--scene",
        str(scene_dir),
        "--method",
        method,
        "--out",
        str(out),
        "--frames",
        str(frames),
        "--seed",
        "1",
    ]
    start = time.perf_counter()
    subprocess.run(full, check=True, capture_output=True, env={**os.environ, **env})
    wall_ms = (time.perf_counter() - start) * 1e3 / frames
    timings = json.loads((out / "render.json").read_text())["timings"]
    steady = timings[1:] or timings
    row = {p: statistics.median(t["ms"].get(p, 0.0) for t in steady) for p in PASSES}
    row["wall_per_frame"] = wall_ms
    row["host_per_frame"] = wall_ms - statistics.mean(t["ms"]["total"] for t in timings)
    if all("cpu_ms" in t for t in steady):
        row["cpu_total"] = statistics.median(t["cpu_ms"]["total"] for t in steady)
    return row


def load_average() -> float:
    return os.getloadavg()[0]


def cpu_cells(rs: list[dict], base: list[dict]) -> str:
    """The median frame CPU ms and its median ratio to Embree's, or dashes (no cpu_ms)."""
    if not all("cpu_total" in x for x in rs + base):
        return "– | –"
    med = statistics.median(x["cpu_total"] for x in rs)
    ratio = statistics.median(x["cpu_total"] / b["cpu_total"] for x, b in zip(rs, base))
    return f"{med:.1f} | {ratio:.2f}"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scene", default="petit_coin")
    ap.add_argument("--resolution", default="320x180")
    ap.add_argument("--method", default="tokuyoshi2024")
    ap.add_argument("--frames", type=int, default=4)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--before-embree", default=None, help="an older Embree binary, run in the same rounds")
    ap.add_argument("--before-vulkan", default=None, help="an older Vulkan binary, run in the same rounds")
    args = ap.parse_args()
    width, height = (int(v) for v in args.resolution.split("x"))
    runs: dict[str, list[dict]] = {}
    load_start = load_average()
    with tempfile.TemporaryDirectory() as tmp:
        scene_dir = Path(tmp) / "scene"
        interchange.write(load_scene(str(resolve(args.scene)), resolution=(width, height)), scene_dir)
        for r in range(args.repeats):
            for label, cmd, env in variants(args.before_embree, args.before_vulkan):
                out = Path(tmp) / f"{label.replace(' ', '-')}-{r}"
                runs.setdefault(label, []).append(run_once(cmd, env, scene_dir, args.method, args.frames, out))
    print(
        f"{args.scene} {args.resolution} {args.method}, {args.frames} frames, {args.repeats} interleaved repeats, "
        "medians; ms (frame timings: frames 1..; wall and host: the process's wall time / frames); "
        f"1-minute load average {load_start:.1f} at the start, {load_average():.1f} at the end"
    )
    print(
        "| backend | " + " | ".join(PASSES) + " | wall / frame | host / frame | frame / Embree's | wall / Embree's"
        " | frame CPU ms | CPU / Embree's |"
    )
    print("|---|" + "---|" * (len(PASSES) + 6))
    base = runs["embree"]
    for label, rs in runs.items():
        med = {k: statistics.median(x[k] for x in rs) for k in rs[0]}
        ratio = statistics.median(x["total"] / b["total"] for x, b in zip(rs, base))
        wall_ratio = statistics.median(x["wall_per_frame"] / b["wall_per_frame"] for x, b in zip(rs, base))
        cells = " | ".join(f"{med[p]:.1f}" for p in PASSES)
        print(
            f"| {label} | {cells} | {med['wall_per_frame']:.1f} | {med['host_per_frame']:.1f} | {ratio:.2f} | "
            f"{wall_ratio:.2f} | {cpu_cells(rs, base)} |",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
