"""Tone-mapped PNGs and false-colour maps for the report (numpy + matplotlib colormaps)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import OpenImageIO as oiio
from matplotlib import colormaps

from core.rec709 import luminance

EXPOSURES = (-2, 0, 2)  # stops; the viewer's exposure slider steps through these

# libpng's defaults (zlib level 6, an adaptive filter a row) cost ~7 ms a 320x180 image; these
# renders and false-colour maps compress better unfiltered, and level 2 is ~4x faster: the
# default batch's 825 PNGs come out ~20% smaller (measured 2026-12-21).
PNG_ATTRIBUTES = {"png:compressionLevel": 2, "png:filter": 0x08}  # PNG_FILTER_NONE


def srgb(linear: np.ndarray) -> np.ndarray:
    x = np.clip(linear, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)


def auto_exposure(reference: np.ndarray) -> float:
    """Scale so the reference's 99th luminance percentile maps to white: one exposure for all."""
    y = luminance(reference)
    p = float(np.percentile(y, 99)) if y.size else 1.0
    return 1.0 / p if p > 0 else 1.0


def write_png(path: str | Path, rgb01: np.ndarray) -> None:
    data = np.ascontiguousarray(np.round(np.clip(rgb01, 0, 1) * 255).astype(np.uint8))
    h, w, c = data.shape
    out = oiio.ImageOutput.create(str(path))
    if out is None:
        raise OSError(f"{path}: cannot write a PNG: {oiio.geterror()}")
    spec = oiio.ImageSpec(w, h, c, oiio.UINT8)
    for name, value in PNG_ATTRIBUTES.items():
        spec.attribute(name, value)
    # a failed open (a folder gone) must raise: write_image on an unopened output crashes
    if not (out.open(str(path), spec) and out.write_image(data) and out.close()):
        raise OSError(f"{path}: cannot write a PNG: {out.geterror() or oiio.geterror()}")


def tonemapped(rgb: np.ndarray, scale: float, stops: float = 0.0) -> np.ndarray:
    return srgb(np.nan_to_num(rgb) * scale * 2.0**stops)


def relative_error_map(rel: np.ndarray, limit: float = 1.0) -> np.ndarray:
    """Signed relative error -> RGB: blue too dark, red too bright, white exact, grey undefined."""
    rgb = colormaps["RdBu_r"](np.clip(np.nan_to_num(rel) / limit * 0.5 + 0.5, 0, 1))[..., :3]
    rgb[np.isnan(rel)] = 0.5
    return rgb


def magnitude_map(values: np.ndarray, limit: float, cmap: str = "magma") -> np.ndarray:
    return colormaps[cmap](np.clip(np.nan_to_num(values) / limit, 0, 1))[..., :3]


def colour_bar(path: str | Path, cmap: str, lo: float, hi: float, label: str) -> None:
    """A small horizontal colour bar PNG (the legend of a false-colour map)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(3.2, 0.5), dpi=110)
    fig.colorbar(
        matplotlib.cm.ScalarMappable(matplotlib.colors.Normalize(lo, hi), colormaps[cmap]),
        cax=ax,
        orientation="horizontal",
    )
    ax.tick_params(labelsize=7)
    ax.set_xlabel(label, fontsize=7)
    fig.savefig(path, format="png", bbox_inches="tight")
    plt.close(fig)
