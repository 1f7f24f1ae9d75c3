"""Saving the report's matplotlib figures as SVG cropped to what they draw, drawing each once.

savefig(bbox_inches="tight") draws the whole figure (ticks, text layout, legend placement) with
its output switched off to find the extent, then draws it again to write it: half of every
plot's time. The extent needs no draw: Figure.get_tightbbox lays out what it measures (ticks,
labels, legend) itself. It is measured here with the renderer print_svg writes through (72
units an inch, TextToPath's glyph metrics), so the saved extent is the one "tight" saves."""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.backends.backend_svg import RendererSVG  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.transforms import Bbox  # noqa: E402

SVG_DPI = 72  # print_svg sets the figure to 72 dpi: one unit a point


def tight_extent(fig: Figure) -> Bbox:
    """The region (inches) savefig(format="svg", bbox_inches="tight") would save."""
    dpi = fig.dpi
    fig.dpi = SVG_DPI
    try:
        width, height = fig.get_size_inches()
        renderer = RendererSVG(width * SVG_DPI, height * SVG_DPI, io.StringIO())
        extent = fig.get_tightbbox(renderer)
    finally:
        fig.dpi = dpi
    pad = matplotlib.rcParams["savefig.pad_inches"]
    return extent.padded(pad, pad)


def save_svg(fig: Figure, path: str | Path) -> None:
    """Write fig as SVG cropped to its tight extent, drawn once, and close it."""
    fig.savefig(path, format="svg", bbox_inches=tight_extent(fig))
    plt.close(fig)
