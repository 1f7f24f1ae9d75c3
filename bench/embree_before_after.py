"""Benchmark (not a test): two Embree binaries (before / after a change) on the same job,
interleaved A B A B ... so that the load of a shared machine falls on both alike. Per binary:
medians over repeats (and frames after the first) of the per-pass ms, the frame's ratio to the
raw-ray baseline of the same frame (--raw-ray-baseline), and ns per initial candidate
(initial ms / (pixels x m_init)). The ratios of the two (frame; initial, temporal and spatial
passes) are taken per repeat, then the median.
The headline figures (total / raw, ns / candidate, before / after) also get the median's 95%
interval (pipeline.analysis.timing: over every steady frame of every repeat, or over the
repeats for the ratios; marked noisy when wider than 10%), and the 1-minute load average is
printed at the start and the end.
The whole process's CPU seconds (EXR writing and set-up included) come with them. Wall ms and,
where the binary records it (timings[].cpu_ms), CPU ms of all threads: on a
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
from pipeline.analysis.timing import median_interval  # noqa: E402
from pipeline.scenes_index import resolve  # noqa: E402
from pipeline.usd.loader import load_scene  # noqa: E402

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
    before, start = resource.getrusage(resource.RUSAGE_CHILDREN), time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, env=env)
    wall, after = time.perf_counter() - start, resource.getrusage(resource.RUSAGE_CHILDREN)
    process_cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    timings = json.loads((out / "render.json").read_text())["timings"]
    timings = timings[1:] or timings
    med = {p: statistics.median(t["ms"].get(p, 0.0) for t in timings) for p in PASSES}
    med["process_wall_s"], med["process_cpu_s"] = wall, process_cpu  # the whole run, EXR writes included
    med["raw_ray_ms"] = statistics.median(t["raw_ray_ms"] for t in timings)
    med["total_over_raw"] = statistics.median(t["ms"]["total"] / t["raw_ray_ms"] for t in timings)
    med["frames_total_over_raw"] = [t["ms"]["total"] / t["raw_ray_ms"] for t in timings]
    med["frames_initial"] = [t["ms"]["initial"] for t in timings]
    if all("cpu_ms" in t for t in timings):
        for p in PASSES:
            med["cpu_" + p] = statistics.median(t["cpu_ms"].get(p, 0.0) for t in timings)
        med["cpu_raw"] = statistics.median(t["cpu_ms"]["raw_rays"] for t in timings)
        med["cpu_total_over_raw"] = statistics.median(t["cpu_ms"]["total"] / t["cpu_ms"]["raw_rays"] for t in timings)
        med["frames_cpu_total_over_raw"] = [t["cpu_ms"]["total"] / t["cpu_ms"]["raw_rays"] for t in timings]
        med["frames_cpu_initial"] = [t["cpu_ms"]["initial"] for t in timings]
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
        print(f"1-minute load average at the start: {os.getloadavg()[0]:.2f}")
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
            intervals = []
            for label, rs in runs.items():
                med = {k: statistics.median(x[k] for x in rs) for k in rs[0] if not k.startswith("frames_")}
                ns = med["initial"] * 1e6 / (pixels * M_INIT)
                cells = " | ".join(f"{med[p]:.1f}" for p in PASSES)
                print(
                    f"| {method} | {label} (wall) | {cells} | {med['raw_ray_ms']:.1f} | {med['total_over_raw']:.2f} | "
                    f"{ns:.1f} |"
                )
                pooled = {k: [v for x in rs for v in x[k]] for k in rs[0] if k.startswith("frames_")}
                to_ns = 1e6 / (pixels * M_INIT)
                intervals.append(
                    f"{method} {label}: total / raw wall {median_interval(pooled['frames_total_over_raw']).text()}, "
                    f"ns/cand wall {median_interval(v * to_ns for v in pooled['frames_initial']).text('.1f')}"
                )
                if "cpu_total" in med:
                    ns = med["cpu_initial"] * 1e6 / (pixels * M_INIT)
                    cells = " | ".join(f"{med['cpu_' + p]:.1f}" for p in PASSES)
                    print(
                        f"| {method} | {label} (CPU) | {cells} | {med['cpu_raw']:.1f} | "
                        f"{med['cpu_total_over_raw']:.2f} | {ns:.1f} |"
                    )
                    intervals[-1] += (
                        f"; CPU {median_interval(pooled['frames_cpu_total_over_raw']).text()}, "
                        f"ns/cand CPU {median_interval(v * to_ns for v in pooled['frames_cpu_initial']).text('.1f')}"
                    )
            pairs = list(zip(runs["before"], runs["after"]))
            speed = median_interval(b["total"] / a["total"] for b, a in pairs)
            init = median_interval(b["initial"] / a["initial"] for b, a in pairs)
            print(f"| {method} | before / after | frame {speed.text()}, initial {init.text()} | | | | | | | | |")
            proc = {k: median_interval(x["process_cpu_s"] for x in runs[k]) for k in runs}
            print(
                f"| {method} | whole process CPU s (frames, EXRs, set-up) | before {proc['before'].text()}, "
                f"after {proc['after'].text()} | | | | | | | | |"
            )
            if all("cpu_total" in x for x in runs["before"] + runs["after"]):
                cpu = median_interval(b["cpu_total"] / a["cpu_total"] for b, a in pairs)
                ratios = ", ".join(
                    f"{p} {median_interval(b['cpu_' + p] / a['cpu_' + p] for b, a in pairs).text()}"
                    for p in ("initial", "temporal", "spatial")
                )
                print(f"| {method} | before / after (CPU) | frame {cpu.text()}, {ratios} | | | | | | | | |")
            for line in intervals:
                print("  " + line)
            print(flush=True)
        print(f"1-minute load average at the end: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
