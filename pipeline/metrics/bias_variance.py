"""Bias and variance apart (docs/spec.md "Metrics"), over S samples of one pixel's estimator:
the images of one job across seeds, or the frames of a static scene.

With I_s the samples, m = mean_s I_s, and per pixel relative quantities over the pixels where
the reference's luminance R > eps (rmspe.default_eps):

    bias^2   = mean_px ((m - R) / R)^2                 (the RMSPE of the mean image, squared)
    variance = mean_px (mean_s (I_s - m)^2) / R^2       (population variance, ddof = 0)
    mse      = mean_px mean_s ((I_s - R) / R)^2

and mse = bias^2 + variance holds exactly (the cross term sums to zero with ddof = 0); `check`
reports |mse - (bias^2 + variance)| so a caller can assert it. Luminance throughout. With few
seeds the bias estimate includes variance / S: compare it to `variance / samples`.
"""

from __future__ import annotations

import numpy as np

from core.rec709 import luminance

from .rmspe import default_eps, relative_mean_error


def bias_variance(
    samples: list[np.ndarray] | np.ndarray, reference: np.ndarray, eps: float | None = None
) -> dict[str, float]:
    stack = np.stack([luminance(s) for s in samples])  # (S, H, W)
    ref = luminance(reference)
    eps = default_eps(ref) if eps is None else eps
    mask = ref > eps
    if not mask.any() or len(stack) == 0:
        nan = float("nan")
        return {"bias": nan, "signed_bias": nan, "variance": nan, "mse": nan, "check": nan, "samples": len(stack)}
    r = ref[mask]
    s = stack[:, mask]
    mean = s.mean(axis=0)
    bias2 = float(np.mean(((mean - r) / r) ** 2))
    variance = float(np.mean(s.var(axis=0) / r**2))
    mse = float(np.mean(((s - r) / r) ** 2))
    mean_image = np.mean(np.stack([np.asarray(x, np.float64) for x in samples]), axis=0)
    return {
        "bias": float(np.sqrt(bias2)),
        "signed_bias": relative_mean_error(mean_image, reference),
        "variance": variance,
        "mse": mse,
        "check": abs(mse - (bias2 + variance)),
        "samples": len(stack),
    }
