"""Benchmark (not a test): what the Mitsuba backend's renders cost beside Embree's.

1. The reference: ms per sample (frame ms / (pixels x spp), spp being the job's samples a pixel)
   of Mitsuba's `direct`-integrator reference and of Embree's reference, same scene, resolution
   and spp, and their ratio.
2. A method frame: Mitsuba's ms per pass (medians over the frames after the first).

    .venv/bin/python bench/mitsuba_costs.py [--scene petit_coin] [--resolution 96x54] [--spp 128]
        [--method tokuyoshi2024] [--frames 6]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from pipeline.job_scene import attach_interchange
from pipeline.scenes_index import resolve
from renderers.base import Job
from renderers.registry import get


def reference_cost(backend: str, scene: str, resolution, spp: int, root: Path) -> dict:
    job = attach_interchange(
        Job(
            scene=str(resolve(scene)),
            backend=backend,
            method="reference",
            out=str(root / f"ref-{backend}"),
            frames=1,
            spp=spp,
            resolution=resolution,
            seed=1,
        )
    )
    t0 = time.perf_counter()
    record = get(backend).render(job).record
    wall = time.perf_counter() - t0
    t = record["timings"][0]
    ms = t["ms"].get("reference", t["ms"]["total"])
    n = resolution[0] * resolution[1] * spp
    return {"ms": ms, "ns_per_sample": ms * 1e6 / n, "wall_s": wall}


def frame_passes(scene: str, method: str, resolution, frames: int, root: Path) -> dict:
    job = attach_interchange(
        Job(
            scene=str(resolve(scene)),
            backend="mitsuba",
            method=method,
            out=str(root / f"frames-{method}"),
            frames=frames,
            resolution=resolution,
            seed=1,
        )
    )
    timings = get("mitsuba").render(job).record["timings"]
    steady = timings[1:] or timings
    keys = list(steady[0]["ms"])
    return {k: statistics.median(t["ms"].get(k, 0.0) for t in steady) for k in keys}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scene", default="petit_coin")
    ap.add_argument("--resolution", default="96x54")
    ap.add_argument("--spp", type=int, default=128)
    ap.add_argument("--method", default="tokuyoshi2024")
    ap.add_argument("--frames", type=int, default=6)
    ap.add_argument("--skip-reference", action="store_true")
    args = ap.parse_args()
    res = tuple(int(v) for v in args.resolution.split("x"))
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        if not args.skip_reference:
            m = reference_cost("mitsuba", args.scene, res, args.spp, root)
            e = reference_cost("embree", args.scene, res, args.spp, root)
            print(f"reference, {args.scene} {args.resolution} {args.spp} spp")
            print("| backend | ms | ns per sample | wall s |\n|---|---|---|---|")
            for name, r in (("mitsuba", m), ("embree", e)):
                print(f"| {name} | {r['ms']:.0f} | {r['ns_per_sample']:.1f} | {r['wall_s']:.1f} |")
            print(f"mitsuba / embree per sample: {m['ns_per_sample'] / e['ns_per_sample']:.2f}")
        p = frame_passes(args.scene, args.method, res, args.frames, root)
        print(f"\n{args.method} frame, {args.scene} {args.resolution}, medians over frames 1..{args.frames - 1}")
        print("| " + " | ".join(p) + " |\n|" + "---|" * len(p))
        print("| " + " | ".join(f"{v:.1f}" for v in p.values()) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
