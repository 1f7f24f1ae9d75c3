"""Temporal delay of animated shadows (METHODS.md "Metrics"): how many frames the method's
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
"""
from __future__ import annotations

import numpy as np

from .images import luminance

SHADOW_FRACTION = 0.5


def _box3(y: np.ndarray) -> np.ndarray:
    p = np.pad(y, 1, mode="edge")
    h, w = y.shape
    return sum(p[i:i + h, j:j + w] for i in range(3) for j in range(3)) / 9.0


def shadow_masks(frames: list[np.ndarray], unshadowed: np.ndarray,
                 fraction: float = SHADOW_FRACTION) -> np.ndarray:
    """(F, H, W) bool; `unshadowed` is the (H, W) luminance of the lit level."""
    return np.stack([_box3(luminance(f)) < fraction * unshadowed for f in frames])


def temporal_delay(method: list[np.ndarray], reference: list[np.ndarray], max_lag: int = 4,
                   fraction: float = SHADOW_FRACTION) -> dict:
    """{"delay": frames, "cost": [per lag], "edge_error": [per frame, lag 0]}."""
    if len(method) != len(reference) or len(method) < 2:
        raise ValueError("temporal delay needs the same number (>= 2) of method and reference frames")
    lit = np.max(np.stack([_box3(luminance(f)) for f in reference]), axis=0)
    sm = shadow_masks(method, lit, fraction)
    sr = shadow_masks(reference, lit, fraction)
    frames = len(method)
    lags = min(max_lag, frames // 2)
    cost = [float(np.mean([np.mean(sm[f] != sr[f - lag]) for f in range(lags, frames)]))
            for lag in range(lags + 1)]
    return {"delay": int(np.argmin(cost)), "cost": cost,
            "edge_error": [float(np.mean(sm[f] != sr[f])) for f in range(frames)]}
