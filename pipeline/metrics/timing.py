"""Time and rays from a render.json (docs/interchange.md "Render output").

Frame 0 is left out of the medians when there is more than one frame: it pays for the BVH
build, first-touch allocations and an empty temporal history, none of which a steady frame has.
Warm-up is not a frame: what a backend pays once a process before its first timed frames (Dr.Jit's
kernel compilation, Vulkan's pipeline creation, Embree's first frames) is render.json's
`warmup`, its `ms` the store's `warmup_ms` (0 on a job whose process had paid it already).

Rays per pixel counts over every pixel of the image, background included; rays per shaded pixel
over the pixels that hold a reservoir (aux.M > 0: initial RIS gives every primary hit M = 1,
RTXDI's convention, and the background M = 0), so a schedule's "2 rays a shaded pixel" reads 2
whatever share of the image is sky.
"""

from __future__ import annotations

import statistics

import numpy as np


def steady_timings(record: dict) -> list[dict]:
    timings = sorted(record.get("timings", []), key=lambda t: t["frame"])
    return timings[1:] if len(timings) > 1 else timings


def timing_summary(record: dict) -> dict[str, float]:
    """{"ms_frame", "ms.<pass>", "warmup_ms", "kernels_compiled_in_frames" (Mitsuba), "rays_per_pixel",
    "rays_per_s"} from one render record (those a record lacks left out)."""
    steady = steady_timings(record)
    if not steady:
        return {}
    out = {"ms_frame": statistics.median(t["ms"]["total"] for t in steady)}
    passes = sorted({p for t in steady for p in t["ms"] if p != "total"})
    for p in passes:
        out[f"ms.{p}"] = statistics.median(t["ms"].get(p, 0.0) for t in steady)
    warmup = record.get("warmup")
    if isinstance(warmup, dict) and "ms" in warmup:
        out["warmup_ms"] = float(warmup["ms"])
    if "kernels_compiled_in_frames" in record:
        out["kernels_compiled_in_frames"] = float(record["kernels_compiled_in_frames"])
    out["rays_per_pixel"] = statistics.fmean(t.get("rays_per_pixel", 0.0) for t in steady)
    total_rays = sum(sum(t.get("rays", {}).values()) for t in steady)
    total_s = sum(t["ms"]["total"] for t in steady) / 1000.0
    out["rays_per_s"] = total_rays / total_s if total_s > 0 else float("nan")
    return out


def rays_per_shaded_pixel(record: dict, confidence: list[np.ndarray]) -> float | None:
    """Mean over the steady frames of shadow rays / shaded pixels; confidence: each frame's
    aux.M (frame order). None where no frame has a shaded pixel (a reference has M = 0)."""
    shaded = {f: int((m > 0).sum()) for f, m in enumerate(confidence)}
    values = [
        t["shadow_rays"] / shaded[t["frame"]]
        for t in steady_timings(record)
        if shaded.get(t["frame"]) and "shadow_rays" in t
    ]
    return statistics.fmean(values) if values else None
