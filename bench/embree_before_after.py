"""Benchmark (not a test): two Embree binaries (before / after a change) on the same job,
interleaved A B A B ... so that the load of a shared machine falls on both alike. Per binary:
medians over repeats (and frames after the first) of the per-pass ms, the frame's ratio to the
raw-ray baseline of the same frame (--raw-ray-baseline), and ns per initial candidate
(initial ms / (pixels x m_init)). The ratios of the two are taken per repeat, then the median.
Wall ms and, where the binary records it (timings[].cpu_ms), CPU ms of all threads: on a
machine shared by other work the CPU figures are the ones the load does not inflate; a binary
without cpu_ms (an older one) is timed by wall clock only.

    .venv/bin/python bench/embree_before_after.py --before OLD_BINARY [--after build/embree/visreuse-embree]
        [--scene petit_coin] [--resolution 1280x720] [--methods tokuyoshi2024,restir] [--frames 4]
        [--repeats 3] [--threads N]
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
from pipeline.usd_loader import load_scene  # noqa: E402

PASSES = ("gbuffer", "initial", "temporal", "spatial", "shade", "total")
M_INIT = 8  # the methods' default m_init (core/params.py)


def run_once(binary: str, scene_dir: Path, method: str, frames: int, out: Path, threads: int | None) -> dict:
    cmd = [
        binary,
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
        "--raw-ray-baseline",
    ]
    if threads:
        cmd += ["--threads", str(threads)]
    env = {**os.environ, "OMP_WAIT_POLICY": os.environ.get("OMP_WAIT_POLICY", "passive")}
    subprocess.run(cmd, check=True, capture_output=True, env=env)
    timings = json.loads((out / "render.json").read_text())["timings"]
    timings = timings[1:] or timings
    med = {p: statistics.median(t["ms"].get(p, 0.0) for t in timings) for p in PASSES}
    med["raw_ray_ms"] = statistics.median(t["raw_ray_ms"] for t in timings)
    med["total_over_raw"] = statistics.median(t["ms"]["total"] / t["raw_ray_ms"] for t in timings)
    if all("cpu_ms" in t for t in timings):
        for p in PASSES:
            med["cpu_" + p] = statistics.median(t["cpu_ms"].get(p, 0.0) for t in timings)
        med["cpu_raw"] = statistics.median(t["cpu_ms"]["raw_rays"] for t in timings)
        med["cpu_total_over_raw"] = statistics.median(t["cpu_ms"]["total"] / t["cpu_ms"]["raw_rays"] for t in timings)
    return med


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--before", required=True)
    ap.add_argument("--after", default=str(ROOT / "build/embree/visreuse-embree"))
    ap.add_argument("--scene", default="petit_coin")
    ap.add_argument("--resolution", default="1280x720")
    ap.add_argument("--methods", default="tokuyoshi2024,restir")
    ap.add_argument("--frames", type=int, default=4)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=None)
    args = ap.parse_args()
    width, height = (int(v) for v in args.resolution.split("x"))
    pixels = width * height
    with tempfile.TemporaryDirectory() as tmp:
        scene_dir = Path(tmp) / "scene"
        interchange.write(load_scene(str(resolve(args.scene)), resolution=(width, height)), scene_dir)
        print(
            f"{args.scene} {args.resolution}, {args.frames} frames, {args.repeats} interleaved repeats, "
            f"medians; ms per pass; ns/cand = initial ms / (pixels x {M_INIT})"
        )
        print("| method | binary | " + " | ".join(PASSES) + " | raw-ray ms | total / raw | ns/cand |")
        print("|---|---|" + "---|" * (len(PASSES) + 3))
        for method in args.methods.split(","):
            runs: dict[str, list[dict]] = {"before": [], "after": []}
            for r in range(args.repeats):
                for label, binary in (("before", args.before), ("after", args.after)):
                    out = Path(tmp) / f"{method}-{label}-{r}"
                    runs[label].append(run_once(binary, scene_dir, method, args.frames, out, args.threads))
            for label, rs in runs.items():
                med = {k: statistics.median(x[k] for x in rs) for k in rs[0]}
                ns = med["initial"] * 1e6 / (pixels * M_INIT)
                cells = " | ".join(f"{med[p]:.1f}" for p in PASSES)
                print(
                    f"| {method} | {label} (wall) | {cells} | {med['raw_ray_ms']:.1f} | {med['total_over_raw']:.2f} | "
                    f"{ns:.1f} |"
                )
                if "cpu_total" in med:
                    ns = med["cpu_initial"] * 1e6 / (pixels * M_INIT)
                    cells = " | ".join(f"{med['cpu_' + p]:.1f}" for p in PASSES)
                    print(
                        f"| {method} | {label} (CPU) | {cells} | {med['cpu_raw']:.1f} | "
                        f"{med['cpu_total_over_raw']:.2f} | {ns:.1f} |"
                    )
            speed = statistics.median(b["total"] / a["total"] for b, a in zip(runs["before"], runs["after"]))
            init = statistics.median(b["initial"] / a["initial"] for b, a in zip(runs["before"], runs["after"]))
            print(
                f"| {method} | before / after | frame {speed:.2f}x, initial {init:.2f}x | | | | | | | | |", flush=True
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
