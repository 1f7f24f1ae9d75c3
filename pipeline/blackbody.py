"""Blackbody colour for UsdLux `inputs:colorTemperature`: usd-core's own
`pxr.UsdLux.BlackbodyTemperatureAsRgb`, the function the schema's `colorTemperature` names.

It returns linear Rec.709 RGB of luminance 1 (Rec.709 weights), so a temperature tints a light
without changing its brightness, and clamps the temperature to the schema's valid range
[1000, 10000] K (20000 K gives 10000 K's colour): the scene then looks as the DCC that authored it
showed it.
"""

from __future__ import annotations

import numpy as np
from pxr import UsdLux

VALID_KELVIN = (1000.0, 10000.0)  # the schema's "valid range"; USD clamps to it


def blackbody_rgb(kelvin: float) -> np.ndarray:
    """Linear Rec.709 RGB of a blackbody at `kelvin`, luminance 1. kelvin must be finite and > 0."""
    if not np.isfinite(kelvin) or kelvin <= 0:
        raise ValueError(f"colour temperature {kelvin!r} K is not a finite positive number")
    return np.array(UsdLux.BlackbodyTemperatureAsRgb(float(kelvin)), dtype=np.float64)
