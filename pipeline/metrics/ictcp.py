"""ICtCp (ITU-R BT.2100 PQ) of linear Rec.709 images in cd/m^2: what colour-science's
RGB_to_RGB (BT.709 -> BT.2020) then RGB_to_ICtCp ("ITU-R BT.2100-2 PQ") compute, from its own
constants, in one 3x3 product, the ST 2084 curve and a second 3x3 product.

Why not colour-science itself: it applies each 3x3 matrix as a batch of one-pixel matmuls
(colour.algebra.vecmul) and the curve through spow's sign and abs, ~25 ms a 320x180 frame, most
of colour leak's time in a batch. Here BT.709 -> BT.2020 -> LMS is one matrix (both have only
nonnegative entries, so colour leak's clip between them never changes a value and the product of
clipped input stays nonnegative: np.power needs no sign), ~5x faster; the values equal
colour-science's to float rounding (tests/test_metrics_ictcp.py)."""

from __future__ import annotations

import numpy as np
from colour.models.rgb.ictcp import MATRIX_ICTCP_LMS_P_TO_ICTCP, MATRIX_ICTCP_RGB_TO_LMS
from colour.models.rgb.transfer_functions.st_2084 import CONSTANTS_ST2084

from ._colour import colour

PQ_PEAK_NITS = 10000.0  # ST 2084's L_p, eotf_inverse_ST2084's default

_BT709_TO_BT2020 = colour.matrix_RGB_to_RGB(
    colour.RGB_COLOURSPACES["ITU-R BT.709"], colour.RGB_COLOURSPACES["ITU-R BT.2020"]
)
_RGB709_TO_LMS = MATRIX_ICTCP_RGB_TO_LMS @ _BT709_TO_BT2020
assert (_BT709_TO_BT2020 >= 0).all() and (MATRIX_ICTCP_RGB_TO_LMS >= 0).all()  # the premise above


def pq(luminance_over_peak: np.ndarray) -> np.ndarray:
    """ST 2084's inverse EOTF of nonnegative values already divided by the peak, in place."""
    k = CONSTANTS_ST2084
    y = np.power(luminance_over_peak, k.m_1, out=luminance_over_peak)
    n = k.c_2 * y
    n += k.c_1
    y *= k.c_3
    y += 1
    n /= y
    return np.power(n, k.m_2, out=n)


def rec709_to_ictcp(rgb: np.ndarray, nits_per_unit: float) -> np.ndarray:
    """(..., 3) linear Rec.709 (negatives clipped to 0) times nits_per_unit cd/m^2 -> ICtCp."""
    rgb = np.asarray(rgb)
    flat = np.clip(rgb.reshape(-1, 3), 0, None, dtype=np.float64)
    lms = flat @ (_RGB709_TO_LMS * (nits_per_unit / PQ_PEAK_NITS)).T
    return (pq(lms) @ MATRIX_ICTCP_LMS_P_TO_ICTCP.T).reshape(rgb.shape)
