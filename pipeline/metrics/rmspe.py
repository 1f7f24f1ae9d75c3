"""Relative root-mean-square percentage error, docs/spec.md "Metrics":

    RMSPE = sqrt(mean over pixels with R > eps of ((I - R) / R)^2)

eps: a pixel whose reference is (nearly) black has no meaningful relative error, so it is left
out. The default is 1e-2 * mean(R) over the image (per channel for the per-channel RMSPE), i.e.
pixels 100x darker than the average: below that, a single firefly's relative error rules a
small image's RMSPE (measured at 96x54: one pixel moved restir's RMSPE from 0.21 to 2.2).
0 < eps is always kept so black images give NaN, not inf.
The result is a fraction (0.596 = 59.6 %).
"""

from __future__ import annotations

import numpy as np

from core.rec709 import luminance

EPS_FRACTION = 1e-2


def default_eps(reference: np.ndarray) -> float:
    return max(EPS_FRACTION * float(np.mean(reference)), float(np.finfo(np.float32).tiny))


def relative_error(image: np.ndarray, reference: np.ndarray, eps: float | None = None) -> np.ndarray:
    """(I - R) / R where R > eps, NaN elsewhere (the false-colour maps use it too)."""
    mask, values = _masked_relative_error(image, reference, eps)
    out = np.full(mask.shape, np.nan)
    out[mask] = values
    return out


def _masked_relative_error(
    image: np.ndarray, reference: np.ndarray, eps: float | None
) -> tuple[np.ndarray, np.ndarray]:
    """The mask R > eps and (I - R) / R at its pixels, in their order."""
    image, reference = np.asarray(image, np.float64), np.asarray(reference, np.float64)
    eps = default_eps(reference) if eps is None else eps
    mask = reference > eps
    ref = reference[mask]
    return mask, (image[mask] - ref) / ref


def scored_relative_errors(image: np.ndarray, reference: np.ndarray, eps: float | None = None) -> np.ndarray:
    """The relative errors of the pixels RMSPE scores (R > eps, not NaN), in raster order."""
    # relative_error's values where it is not NaN, in its order (the same mean, bit for bit),
    # without the full-size NaN plane: a batch computes this four times a frame.
    rel = _masked_relative_error(image, reference, eps)[1]
    return rel[~np.isnan(rel)]  # a NaN pixel of a broken image is left out, as relative_error's


def rmspe_plane(image: np.ndarray, reference: np.ndarray, eps: float | None = None) -> float:
    rel = scored_relative_errors(image, reference, eps)
    if not rel.size:
        return float("nan")
    return float(np.sqrt(np.mean(rel**2)))


def rmspe(image: np.ndarray, reference: np.ndarray, eps: float | None = None) -> float:
    """RMSPE of the Rec.709 luminance of two (H, W, 3) images."""
    return rmspe_plane(luminance(image), luminance(reference), eps)


def rmspe_channels(image: np.ndarray, reference: np.ndarray) -> dict[str, float]:
    """{"R": ..., "G": ..., "B": ...}, each with its own default eps."""
    return {c: rmspe_plane(image[..., i], reference[..., i]) for i, c in enumerate("RGB")}


def relative_mean_error(image: np.ndarray, reference: np.ndarray) -> float:
    """Signed bias of the image's total luminance: sum(I - R) / sum(R) (-0.153 = 15.3 % darker)."""
    return relative_mean_error_of_luminance(luminance(image), luminance(reference))


def relative_mean_error_of_luminance(li: np.ndarray, lr: np.ndarray) -> float:
    """relative_mean_error of luminances already computed."""
    total = float(lr.sum())
    return float((li.sum() - total) / total) if total > 0 else float("nan")
