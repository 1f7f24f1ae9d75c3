"""Time and rays from a render.json (docs/interchange.md "Render output").

Frame 0 is left out of the medians when there is more than one frame: it pays for the BVH
build, first-touch allocations and an empty temporal history, none of which a steady frame has.
"""
from __future__ import annotations

import statistics


def steady_timings(record: dict) -> list[dict]:
    timings = sorted(record.get("timings", []), key=lambda t: t["frame"])
    return timings[1:] if len(timings) > 1 else timings


def timing_summary(record: dict) -> dict[str, float]:
    """{"ms_frame", "ms.<pass>", "rays_per_pixel", "rays_per_s"} from one render record."""
    steady = steady_timings(record)
    if not steady:
        return {}
    out = {"ms_frame": statistics.median(t["ms"]["total"] for t in steady)}
    passes = sorted({p for t in steady for p in t["ms"] if p != "total"})
    for p in passes:
        out[f"ms.{p}"] = statistics.median(t["ms"].get(p, 0.0) for t in steady)
    out["rays_per_pixel"] = statistics.fmean(t.get("rays_per_pixel", 0.0) for t in steady)
    total_rays = sum(sum(t.get("rays", {}).values()) for t in steady)
    total_s = sum(t["ms"]["total"] for t in steady) / 1000.0
    out["rays_per_s"] = total_rays / total_s if total_s > 0 else float("nan")
    return out
