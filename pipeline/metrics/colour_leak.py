"""Colour leak (docs/spec.md "Metrics"): colour of invisible lights showing up in shadow, which
WIS-averaged scalar visibility allows when the target is luminance.

Mask: for channel c, the pixels where the reference is dark in c *relative to its own
luminance*, R_c < DARK_FRACTION * Y(R) (and Y(R) > eps, so black pixels are out). A region lit
only by green and blue lights has R_r ~ 0 there, so any red is leak. DARK_FRACTION = 0.05.

Reported, per channel c in R, G, B:
- ratio_in_c  = sum I_c / sum R_c over the mask (NaN where the reference has no energy there),
- ratio_out_c = the same over the other lit pixels (should stay ~1: the control),
- leak_c      = mean over the mask of (I_c - R_c) / Y(R), a fraction of the local luminance;
and `leak`, the same pooled over the three masks, beside `luminance_bias` = sum(Y(I) - Y(R)) /
sum Y(R) so a darkening method (negative luminance bias) is not read as colour leak.
The colour-difference map is delta E ITP (ITU-R BT.2124) on ICtCp: ICtCp wants absolute
luminance in BT.2020, so both images go Rec.709 linear -> BT.2020 linear, scaled so the
reference's mean luminance is 100 cd/m^2 (a typical SDR white), then ICtCp (PQ). 1 unit ~ a
just-noticeable difference.
Caveat: the mask is chosen on the reference, so a noisy reference selects pixels where its
noise happened to be low and reads that as leak; give the reference enough spp (the default
spec's is small for speed).
"""

from __future__ import annotations

import numpy as np

from core.rec709 import luminance

from .ictcp import rec709_to_ictcp
from .kept import Kept, pixels_key
from .rmspe import default_eps, relative_mean_error_of_luminance

DARK_FRACTION = 0.05
MEAN_NITS = 100.0


def dark_masks(reference: np.ndarray, dark_fraction: float = DARK_FRACTION) -> np.ndarray:
    """(H, W, 3) bool: reference dark in that channel relative to its luminance."""
    y = luminance(reference)
    return _dark_masks(reference, y, y > default_eps(y), dark_fraction)


def _dark_masks(reference: np.ndarray, y: np.ndarray, lit: np.ndarray, dark_fraction: float) -> np.ndarray:
    return (reference < dark_fraction * y[..., None]) & lit[..., None]


def delta_e_itp(image: np.ndarray, reference: np.ndarray, mean_nits: float = MEAN_NITS) -> np.ndarray:
    """(H, W) delta E ITP between two linear Rec.709 images."""
    return _delta_e_itp(image, reference, float(np.mean(luminance(reference))), mean_nits)


def _delta_e_itp(image: np.ndarray, reference: np.ndarray, mean_y: float, mean_nits: float = MEAN_NITS) -> np.ndarray:
    scale = mean_nits / mean_y if mean_y > 0 else 1.0
    return _delta_e_itp_planes(_itp_planes(_ictcp(image, scale)), _reference_planes(reference, scale))


def _ictcp(rgb: np.ndarray, scale: float) -> np.ndarray:
    # colour.RGB_to_RGB (BT.709 -> BT.2020) then colour.RGB_to_ICtCp ("ITU-R BT.2100-2 PQ") of
    # the clipped image times scale, in one matrix product (pipeline/metrics/ictcp.py)
    return rec709_to_ictcp(rgb, scale)


def _itp_planes(ictcp: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """I, T and P of colour.difference.delta_E_ITP (T = C_T / 2), as it splits them."""
    return ictcp[..., 0], ictcp[..., 1] * 0.5, ictcp[..., 2]


def _delta_e_itp_planes(image: tuple, reference: tuple) -> np.ndarray:
    """colour.difference.delta_E_ITP(image's ICtCp, reference's) from their planes: the same
    operations on the same values in the same order (the same bits), without splitting the
    reference again for every frame scored against it."""
    (i_1, t_1, p_1), (i_2, t_2, p_2) = image, reference
    return 720 * np.sqrt(((i_2 - i_1) ** 2) + ((t_2 - t_1) ** 2) + ((p_2 - p_1) ** 2))


# A batch scores every frame of every job of a scene against the same reference frame: its
# ICtCp planes are kept for the last few references seen, keyed by the pixels themselves as
# given (a frame's float32, half the bytes of a float64 copy to hash) and their type; and by the
# array itself, which a batch passes again for each job (the entry keeps it alive, so its id is
# not another array's; a reference is never written after it is read): no hash of its pixels
# for every frame (~1 ms a 320x180 frame, a fifth of colour leak's time).
_REFERENCE_ICTCP = Kept(items=8)
_REFERENCE_BY_ARRAY = Kept(items=8)


def _reference_planes(reference: np.ndarray, scale: float) -> tuple:
    ref = np.ascontiguousarray(reference)
    return _REFERENCE_BY_ARRAY.get((id(ref), scale), lambda: (ref, _reference_planes_by_pixels(ref, scale)))[1]


def _reference_planes_by_pixels(ref: np.ndarray, scale: float) -> tuple:
    return _REFERENCE_ICTCP.get((pixels_key(ref), ref.dtype.str, scale), lambda: _itp_planes(_ictcp(ref, scale)))


def colour_leak(image: np.ndarray, reference: np.ndarray, dark_fraction: float = DARK_FRACTION) -> dict[str, float]:
    given_reference = reference
    image, reference = np.asarray(image, np.float64), np.asarray(reference, np.float64)
    y = luminance(reference)
    lit = y > default_eps(y)
    # dark_masks, and each channel as a plane of its own: the masked selections below are then
    # of contiguous memory, each made once (the same elements in the same order: the same sums)
    masks = np.ascontiguousarray(np.moveaxis(_dark_masks(reference, y, lit, dark_fraction), -1, 0))
    ref_planes, img_planes = np.moveaxis(reference, -1, 0).copy(), np.moveaxis(image, -1, 0).copy()
    out: dict[str, float] = {}
    pooled: list[np.ndarray] = []
    for i, c in enumerate("RGB"):
        m, ref_c, img_c = masks[i], ref_planes[i], img_planes[i]
        other = lit & ~m
        ref_m, img_m = ref_c[m], img_c[m]
        ref_in, ref_out = ref_m.sum(), ref_c[other].sum()
        out[f"ratio_in_{c}"] = float(img_m.sum() / ref_in) if ref_in > 0 else float("nan")
        out[f"ratio_out_{c}"] = float(img_c[other].sum() / ref_out) if ref_out > 0 else float("nan")
        leak = (img_m - ref_m) / y[m]
        out[f"leak_{c}"] = float(leak.mean()) if leak.size else float("nan")
        out[f"mask_fraction_{c}"] = float(m.mean())
        pooled.append(leak)
    leaks = np.concatenate(pooled)
    out["leak"] = float(leaks.mean()) if leaks.size else float("nan")
    out["luminance_bias"] = relative_mean_error_of_luminance(luminance(image), y)
    de = _delta_e_itp(image, given_reference, float(np.mean(y)))
    out["delta_e_itp"] = float(np.mean(de))
    any_mask = masks.any(axis=0)
    out["delta_e_itp_dark"] = float(np.mean(de[any_mask])) if any_mask.any() else float("nan")
    return out
