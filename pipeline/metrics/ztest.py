"""Block Z-test of a mean image against a reference (Mitsuba's render-test idea, per block).

The image is cut into b x b blocks; each block's mean over S independent renders is compared
with the reference block mean. The variance of the difference is the spread of the S block
means / S plus the reference's own variance of the block mean (from its var channels). A
Sidak-corrected two-sided level over all blocks keeps the family-wise false-alarm rate at
`alpha`; with S small the t distribution (S - 1 degrees of freedom) replaces the normal one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats


@dataclass
class ZTestResult:
    z: np.ndarray  # (by, bx) z scores (nan where the block has no signal)
    threshold: float  # |z| above this fails
    passed_fraction: float
    blocks: int

    @property
    def worst(self) -> float:
        return float(np.nanmax(np.abs(self.z))) if np.isfinite(self.z).any() else 0.0


def block_means(img: np.ndarray, block: int) -> np.ndarray:
    """(..., H, W) -> (..., H//b, W//b) block means (a partial edge block is dropped)."""
    h, w = img.shape[-2] // block * block, img.shape[-1] // block * block
    x = img[..., :h, :w]
    return x.reshape(*x.shape[:-2], h // block, block, w // block, block).mean(axis=(-3, -1))


def block_ztest(
    samples: np.ndarray, reference: np.ndarray, reference_var: np.ndarray | None, block: int = 8, alpha: float = 0.01
) -> ZTestResult:
    """samples: (S, H, W) one channel of S independent renders; reference/var: (H, W)."""
    s = samples.shape[0]
    means = block_means(samples.astype(np.float64), block)  # (S, by, bx)
    ref = block_means(reference.astype(np.float64), block)
    # One render has no spread to measure: its variance is then the reference's alone.
    var = means.var(axis=0, ddof=1) / s if s > 1 else np.zeros_like(means[0])
    if reference_var is not None:
        n = block * block
        var = var + block_means(reference_var.astype(np.float64), block) / n
    diff = means.mean(axis=0) - ref
    signal = (var > 0) | (np.abs(diff) > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.where(var > 0, diff / np.sqrt(var), np.where(np.abs(diff) > 0, np.inf, 0.0))
    z = np.where(signal, z, np.nan)
    count = int(np.isfinite(z).sum() + np.isinf(z).sum())
    per_block = 1 - (1 - alpha) ** (1 / max(count, 1))
    quantile = 1 - per_block / 2
    threshold = float(stats.t.ppf(quantile, df=s - 1) if s > 1 else stats.norm.ppf(quantile))
    tested = z[~np.isnan(z)]
    passed = float((np.abs(tested) <= threshold).mean()) if tested.size else 1.0
    return ZTestResult(z, threshold, passed, count)
