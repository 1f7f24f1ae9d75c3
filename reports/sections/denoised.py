"""The report's "after denoising" parts (pipeline/denoise/): the denoised metrics' column set of
the overview's table, their win matrices, and each method's denoised image beside its raw one in
a scene's gallery (in the same viewer: the same exposure slider). Present only where the run
scored denoised frames (the spec's [denoise])."""

from __future__ import annotations

import numpy as np

from core.exr import read_exr
from pipeline.denoise import cache, oidn_filter
from pipeline.denoise.scoring import PREFIX
from renderers.base import RenderResult

from .. import images as im

LABEL = "after denoising"
# (metric, header, format): the overview table's column set, beside the raw columns
TABLE_COLUMNS = [
    (PREFIX + "rmspe", f"RMSPE {LABEL}", "pct"),
    (PREFIX + "rel_mean_error", f"mean error {LABEL}", "pct"),
    (PREFIX + "flip", f"FLIP {LABEL}", "f3"),
    (PREFIX + "leak", f"colour leak {LABEL}", "pct"),
]
# the win matrices (overview_matrix.py), on the cross-reference backend as the raw accuracy
MATRIX_METRICS = [(PREFIX + "rmspe", f"RMSPE {LABEL}", "pct"), (PREFIX + "flip", f"FLIP {LABEL}", "f3")]


def scored(wide) -> bool:
    """Whether the run scored any denoised frame."""
    return PREFIX + "rmspe" in wide and bool(wide[PREFIX + "rmspe"].notna().any())


def table_columns(wide) -> list[tuple[str, str, str]]:
    return TABLE_COLUMNS if scored(wide) else []


def gallery_entry(ctx, tag: str, method: str, out: str, key: str, scale: float) -> dict | None:
    """The denoised last frame of a method job that was denoised (its store row has
    denoised.rmspe), as a gallery entry with the raw entries' exposure stops; None otherwise.
    It comes from the denoised-frame cache (denoised again only where the cache is gone)."""
    metrics = ctx.wide[ctx.wide.job_key == key]
    if metrics.empty or not np.isfinite(metrics.iloc[0].get(PREFIX + "rmspe", np.nan)):
        return None
    if not oidn_filter.available()[0]:
        return None
    frame = read_exr(RenderResult.load(out).frames[-1])
    rgb = cache.denoised_frame(frame, cache.folder_for(out)).rgb
    label = f"{method} {LABEL}"
    stops = {}
    for s in im.EXPOSURES:
        path, url = ctx.path("images", f"{tag}_{method}_denoised_{s:+d}.png")
        im.write_png(path, im.tonemapped(rgb, scale, s))
        stops[str(s)] = url
    m = metrics.iloc[0]
    caption = " · ".join(
        f"{name} {100 * m[col]:.1f}%"
        for col, name in (
            (PREFIX + "rmspe", "RMSPE"),
            (PREFIX + "rel_mean_error", "mean error"),
            (PREFIX + "leak", "leak"),
        )
        if col in m and np.isfinite(m[col])
    )
    return {"label": label, "stops": stops, "image": stops["0"], "caption": caption, "denoised": True}
