"""Benchmark (not a test): the Embree backend's ms per pass for every method at 640x360 and
1280x720 on the shadow-noise scene, and the frame time's ratio to a bare Embree loop over the
same number of shadow rays in the same binary (how close the ReSTIR logic stays to the ray
tracing limit). Figures are medians over frames after the first, in one run.

    .venv/bin/python bench/embree_passes.py [--scene petit_coin] [--frames 6] [--markdown]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from core.params import METHODS  # noqa: E402
from pipeline.job_scene import attach_interchange
from pipeline.scenes_index import resolve  # noqa: E402
from renderers.base import Job  # noqa: E402
from renderers.registry import get  # noqa: E402

PASSES = ("gbuffer", "initial", "temporal", "spatial", "shade")


def measure(scene: str, method: str, resolution, frames: int, root: Path) -> dict:
    job = attach_interchange(
        Job(
            scene=str(resolve(scene)),
            backend="embree",
            method=method,
            out=str(root / f"{method}-{resolution[0]}"),
            frames=frames if method != "reference" else 2,
            spp=16,
            resolution=resolution,
            seed=1,
        )
    )
    record = get("embree").render(job, raw_ray_baseline=True).record
    timings = record["timings"][1:] or record["timings"]

    def med(key):
        return statistics.median(t["ms"].get(key, 0.0) for t in timings)

    out = {p: med(p) for p in PASSES + ("reference", "total")}
    out["rays_per_pixel"] = statistics.median(t["rays_per_pixel"] for t in timings)
    out["raw_ray_ms"] = statistics.median(t.get("raw_ray_ms", float("nan")) for t in timings)
    out["mrays_per_s"] = statistics.median(t["shadow_rays"] / max(t.get("raw_ray_ms", 0), 1e-9) / 1e3 for t in timings)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scene", default="petit_coin")
    ap.add_argument("--frames", type=int, default=6)
    ap.add_argument("--resolutions", default="640x360,1280x720")
    args = ap.parse_args()
    resolutions = [tuple(int(v) for v in r.split("x")) for r in args.resolutions.split(",")]
    print(f"scene {args.scene}, {args.frames} frames, medians over frames 1..; ms per pass")
    header = (
        "| resolution | method | "
        + " | ".join(PASSES)
        + " | reference | total ms | rays/px | raw-ray ms | total / raw |"
    )
    print(header)
    print("|" + "---|" * (header.count("|") - 1))
    with tempfile.TemporaryDirectory() as tmp:
        for res in resolutions:
            for method in METHODS:
                m = measure(args.scene, method, res, args.frames, Path(tmp))
                ratio = m["total"] / m["raw_ray_ms"] if m["raw_ray_ms"] > 0 else float("nan")
                cells = " | ".join(f"{m[p]:.1f}" for p in PASSES + ("reference",))
                print(
                    f"| {res[0]}x{res[1]} | {method} | {cells} | {m['total']:.1f} | {m['rays_per_pixel']:.2f} | "
                    f"{m['raw_ray_ms']:.1f} | {ratio:.1f} |",
                    flush=True,
                )
    return 0


if __name__ == "__main__":
    sys.exit(main())
