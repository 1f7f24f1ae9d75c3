"""Rec.709 luminance: the target function p_hat of docs/spec.md and every metric's luminance."""

from __future__ import annotations

import numpy as np

REC709 = np.array([0.2126, 0.7152, 0.0722], dtype=np.float64)


def luminance(rgb: np.ndarray) -> np.ndarray:
    """Luminance of (..., 3) linear Rec.709 RGB, as float64."""
    return np.asarray(rgb, dtype=np.float64) @ REC709
