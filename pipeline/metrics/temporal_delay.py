"""Temporal delay of animated shadows (docs/spec.md "Metrics"): how many frames the method's
shadows trail the reference's.

Shadow masks: per frame, a pixel is in shadow when its (3x3 box-filtered, to calm the noise of
a 1-2 rays/pixel method) luminance is below SHADOW_FRACTION of the reference's unshadowed
level there. The unshadowed level is the per-pixel maximum of the reference over all frames:
a moving shadow uncovers each pixel it crosses at some frame; pixels that are never lit are
in shadow for both and cost nothing.

Estimator: for lag in 0..L, cost(lag) = mean over frames f in [L, F) (the same frames for every
lag, so the costs compare) of the fraction of pixels where shadow_method[f] != shadow_ref[f - lag];
delay = argmin cost. Noise adds the same mismatch to every lag, so it shifts the costs, not the
argmin. L = min(max_lag, F // 2).

Sub-frame delay: reuse that WIS visibility chains through the history lags by a fraction of a
frame, which whole-frame masks cannot see. Each frame's shadow is summarised by the centroid of
its darkness, lit - Y (signed, so zero-mean noise adds nothing on average), over the pixels the reference's shadow sweeps (where the
reference varies by > SWEPT_FRACTION of the lit level over the frames); `delay_subframe` is the
shift tau in [0, L] (steps of TAU_STEP) that best fits the method's centroids to the
reference's centroid track, linearly interpolated at f - tau, in least squares.
"""

from __future__ import annotations

import numpy as np

from core.rec709 import luminance

SHADOW_FRACTION = 0.5
SWEPT_FRACTION = 0.3
TAU_STEP = 0.05


def _box3(y: np.ndarray) -> np.ndarray:
    p = np.pad(y, 1, mode="edge")
    h, w = y.shape
    return np.asarray(sum(p[i : i + h, j : j + w] for i in range(3) for j in range(3))) / 9.0


def shadow_masks(frames: list[np.ndarray], unshadowed: np.ndarray, fraction: float = SHADOW_FRACTION) -> np.ndarray:
    """(F, H, W) bool; `unshadowed` is the (H, W) luminance of the lit level."""
    return np.stack([_box3(luminance(f)) < fraction * unshadowed for f in frames])


def temporal_delay(
    method: list[np.ndarray], reference: list[np.ndarray], max_lag: int = 4, fraction: float = SHADOW_FRACTION
) -> dict:
    """{"delay": frames, "cost": [per lag], "edge_error": [per frame, lag 0]}."""
    if len(method) != len(reference) or len(method) < 2:
        raise ValueError("temporal delay needs the same number (>= 2) of method and reference frames")
    lit = np.max(np.stack([_box3(luminance(f)) for f in reference]), axis=0)
    sm = shadow_masks(method, lit, fraction)
    sr = shadow_masks(reference, lit, fraction)
    frames = len(method)
    lags = min(max_lag, frames // 2)
    cost = [float(np.mean([np.mean(sm[f] != sr[f - lag]) for f in range(lags, frames)])) for lag in range(lags + 1)]
    return {
        "delay": int(np.argmin(cost)),
        "cost": cost,
        "delay_subframe": subframe_delay(method, reference, lit, lags),
        "edge_error": [float(np.mean(sm[f] != sr[f])) for f in range(frames)],
    }


def darkness_centroids(frames: list[np.ndarray], lit: np.ndarray, swept: np.ndarray) -> np.ndarray:
    """(F, 2) centroid (x, y) of the darkness lit - Y over the swept pixels; NaN where none is dark."""
    h, w = lit.shape
    ys, xs = np.mgrid[0:h, 0:w]
    out = []
    for f in frames:
        d = np.where(swept, lit - _box3(luminance(f)), 0.0)
        total = d.sum()
        out.append((np.nan, np.nan) if total <= 0 else ((d * xs).sum() / total, (d * ys).sum() / total))
    return np.array(out, dtype=np.float64)


def subframe_delay(method: list[np.ndarray], reference: list[np.ndarray], lit: np.ndarray, lags: int) -> float:
    ref_y = np.stack([_box3(luminance(f)) for f in reference])
    swept = (lit - ref_y.min(axis=0)) > SWEPT_FRACTION * np.maximum(lit, 1e-12)
    if lags < 1 or not swept.any():
        return 0.0
    cm, cr = darkness_centroids(method, lit, swept), darkness_centroids(reference, lit, swept)
    frames = np.arange(lags, len(method))
    best, best_err = 0.0, np.inf
    for tau in np.arange(0.0, lags + 1e-9, TAU_STEP):
        t = frames - tau
        lo = np.floor(t).astype(int)
        hi = np.minimum(lo + 1, len(reference) - 1)
        a = (t - lo)[:, None]
        predicted = (1 - a) * cr[lo] + a * cr[hi]
        err = np.nanmean(np.sum((cm[frames] - predicted) ** 2, axis=1))
        if np.isfinite(err) and err < best_err - 1e-12:
            best, best_err = float(tau), err
    return best
