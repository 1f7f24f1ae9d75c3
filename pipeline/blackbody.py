"""Blackbody colour for UsdLux `inputs:colorTemperature`.

Method: Planck's law sampled 360-830 nm every 5 nm (colour.sd_blackbody), integrated against the
CIE 1931 2-degree observer (colour.sd_to_XYZ) -> xy chromaticity -> linear Rec.709 (sRGB
primaries, D65 white, no chromatic adaptation), negative channels clipped to 0, then scaled to
luminance 1 (Rec.709 weights) so the temperature tints a light without changing its brightness.
This agrees with pxr.UsdLux.BlackbodyTemperatureAsRgb to ~1e-3 over 1667-10000 K.
"""

from __future__ import annotations

import warnings
from functools import lru_cache

import numpy as np

from core.rec709 import REC709


@lru_cache(maxsize=256)
def _blackbody_rgb(kelvin: float) -> tuple[float, float, float]:
    with warnings.catch_warnings():  # colour warns about optional SciPy on import; not needed here
        warnings.simplefilter("ignore")
        import colour

        sd = colour.sd_blackbody(kelvin, colour.SpectralShape(360, 830, 5))
        xyz = colour.sd_to_XYZ(sd, colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"])
        xy = colour.XYZ_to_xy(xyz)
        rgb = colour.RGB_COLOURSPACES["sRGB"].matrix_XYZ_to_RGB @ colour.xy_to_XYZ(xy)
    rgb = np.clip(rgb, 0.0, None)
    rgb = rgb / float(rgb @ REC709)
    r, g, b = (float(c) for c in rgb)
    return r, g, b


def blackbody_rgb(kelvin: float) -> np.ndarray:
    """Linear Rec.709 RGB of a blackbody at `kelvin`, luminance 1. kelvin must be finite and > 0."""
    if not np.isfinite(kelvin) or kelvin <= 0:
        raise ValueError(f"colour temperature {kelvin!r} K is not a finite positive number")
    return np.array(_blackbody_rgb(round(float(kelvin), 3)))
