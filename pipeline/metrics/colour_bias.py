"""Colour bias: the part of a method's expected error that changes colour, not brightness.
Colour leak (colour_leak.py) finds it where the reference is dark in one channel (a region lit
by a subset of coloured lights); in a scene whose every region sees a mix of colours (a white
light and coloured walls under instant radiosity, the talk's colour-leak case) that mask is
empty, and this is the measure that still sees a leak.

Leak is regional (a whole shadow takes the wrong colour), while one ReSTIR sample gives a pixel
the colour of one light: per pixel the colour noise is ~100% and a few seeds cannot resolve a
bias of a few percent. So the error is pooled over blocks of B x B pixels first. Per block k,
over S samples I_s (one job's last frame across seeds): Ibar_ks = the block mean of I_s (RGB),
m_k = mean_s Ibar_ks, R_k the block mean of the reference, b_k = m_k - R_k. Its component along
R_k is a pure brightening or darkening (Bitterli's keeps the colour); the rest, P_k b_k with
P_k = 1 - Rhat_k Rhat_k^T, is colour bias. Relative to the reference's luminance, pooled:

    colour_bias^2 = sum_k n_k (|P_k b_k|^2 - tr(P_k Sigma_k P_k) / S - tr(P_k D_k P_k)) / sum_k n_k Y_k^2

Sigma_k is the across-seed covariance of Ibar_ks (ddof 1; across seeds, so the correlation that
spatial reuse puts between neighbouring pixels is in it), D_k the variance of the reference's
block mean (its EXR variance channels / n_k^2: reference pixels are independent), n_k the
block's pixels with Y > eps (rmspe.default_eps). Both noise terms would otherwise read as bias,
so their expected contribution is taken out: the estimate is unbiased for the squared colour
bias; its square root is clamped at 0. `noise_floor` (the square root of what was taken out)
says how small a bias the number can resolve. A fraction: 0.05 = colour off by 5% of the
luminance (root mean square over blocks, weighted by pixels).
"""

from __future__ import annotations

import numpy as np

from core.rec709 import luminance

from .rmspe import default_eps

BLOCK = 8


def _block_sums(a: np.ndarray, mask: np.ndarray, block: int) -> np.ndarray:
    """Sum over each block of a (..., H, W, C) where mask (H, W): (..., KH, KW, C)."""
    h, w = mask.shape
    kh, kw = -(-h // block), -(-w // block)
    pad = [(0, 0)] * (a.ndim - 3) + [(0, kh * block - h), (0, kw * block - w), (0, 0)]
    a = np.pad(np.where(mask[..., None], a, 0.0), pad)
    a = a.reshape(a.shape[:-3] + (kh, block, kw, block, a.shape[-1]))
    return a.sum(axis=(-4, -2))


def colour_bias(
    samples: list[np.ndarray] | np.ndarray,
    reference: np.ndarray,
    reference_variance: np.ndarray | None = None,
    eps: float | None = None,
    block: int = BLOCK,
) -> dict[str, float]:
    stack = np.stack([np.asarray(s, np.float64) for s in samples])  # (S, H, W, 3)
    ref = np.asarray(reference, np.float64)
    y = luminance(ref)
    eps = default_eps(y) if eps is None else eps
    mask = y > eps
    n_s = stack.shape[0]
    nan = float("nan")
    if n_s < 2 or not mask.any():
        return {"colour_bias": nan, "noise_floor": nan, "samples": n_s}
    count = _block_sums(np.ones(mask.shape + (1,)), mask, block)[..., 0]  # (KH, KW)
    keep = count > 0
    n = count[keep]  # (K,)
    r = (_block_sums(ref, mask, block)[keep]) / n[:, None]  # (K, 3)
    ibar = _block_sums(stack, mask, block)[:, keep] / n[None, :, None]  # (S, K, 3)
    rhat = r / np.maximum(np.linalg.norm(r, axis=1, keepdims=True), 1e-30)

    def perp(v):
        return v - np.sum(v * rhat, axis=-1, keepdims=True) * rhat

    m = ibar.mean(axis=0)
    b_perp2 = np.sum(perp(m - r) ** 2, axis=-1)
    sample_floor = np.sum(perp(ibar - m) ** 2, axis=(0, 2)) / (n_s - 1) / n_s  # tr(P Sigma P) / S
    ref_floor = np.zeros_like(n)
    if reference_variance is not None:
        d = _block_sums(np.asarray(reference_variance, np.float64), mask, block)[keep] / n[:, None] ** 2
        ref_floor = np.sum(d * (1.0 - rhat**2), axis=1)  # tr(P D P), D diagonal
    yk2 = np.sum(n * luminance(r) ** 2)
    value = float(np.sum(n * (b_perp2 - sample_floor - ref_floor))) / yk2
    floor = float(np.sum(n * (sample_floor + ref_floor))) / yk2
    return {"colour_bias": float(np.sqrt(max(value, 0.0))), "noise_floor": float(np.sqrt(floor)), "samples": n_s}
