"""One benchmark measurement: render a job and reduce its render.json to medians over the
steady frames (frame 0 pays for the BVH build and first touches), plus the wall time of the
whole call (USD load, interchange, process start) and, on the native backends (Embree, Vulkan),
the time of the frame's shadow rays traced bare (`--raw-ray-baseline`)."""

from __future__ import annotations

import statistics
import time
from pathlib import Path

from core.params import parse_sets
from pipeline.job_scene import attach_interchange
from renderers.base import Job
from renderers.registry import get

PASSES = ("bvh", "emitters", "gbuffer", "initial", "temporal", "spatial", "shade")


def measure(
    scene: str | Path, backend: str, method: str, resolution: tuple[int, int], frames: int, out: Path, **params
) -> dict:
    params = parse_sets(params)
    job = attach_interchange(
        Job(
            scene=str(scene),
            backend=backend,
            method=method,
            out=str(out),
            params=params,
            frames=frames,
            resolution=(resolution[0], resolution[1]),
            seed=1,
        )
    )
    renderer = get(backend)
    start = time.perf_counter()
    # Only some renderers take raw_ray_baseline (Renderer.render's contract does not).
    baseline = {"raw_ray_baseline": True} if getattr(renderer, "supports_raw_ray_baseline", False) else {}
    record = renderer.render(job, **baseline).record
    wall = time.perf_counter() - start
    steady = record["timings"][1:] or record["timings"]
    med = lambda f: statistics.median(f(t) for t in steady)  # noqa: E731
    w, h = resolution
    row = {
        "backend": backend,
        "method": method,
        "width": w,
        "height": h,
        "frames": frames,
        "m_init": params["m_init"],
        "wall_s": wall,
        "traversal": record.get("traversal", backend),
        "ms_frame": med(lambda t: t["ms"]["total"]),
        "frame_ms": [t["ms"]["total"] for t in steady],
        "rays_per_pixel": med(lambda t: t.get("rays_per_pixel", float("nan"))),
    }
    for p in PASSES:
        row[f"ms.{p}"] = med(lambda t, p=p: t["ms"].get(p, float("nan")))
    # Light sampling must stay O(1) a sample: this is the number that should not grow with lights.
    row["ns_per_candidate"] = 1e6 * row["ms.initial"] / (w * h * params["m_init"])
    raw = [t["raw_ray_ms"] for t in steady if "raw_ray_ms" in t]
    row["raw_ray_ms"] = statistics.median(raw) if raw else float("nan")
    row["total_over_raw"] = row["ms_frame"] / row["raw_ray_ms"] if raw and row["raw_ray_ms"] > 0 else float("nan")
    return row
