"""How far apart two renders of one integrand are in their whole-image mean, with a standard
error from the images' own variance: what reproduce's "statistical" verdict and nightly's
cross-backend check decide on (significance.py's TOST and t-test then apply).

The difference is relative to `old`'s luminance mean. Its standard error comes from
- the var channels where both images have them (references: exact, every pixel independent):
  se = sqrt(sum var_new + sum var_old) / N;
- else the B block means n_b, o_b of the two images, as a ratio estimator R = sum n_b / sum o_b:
  its residuals n_b - R o_b hold the noise alone, whether the images agree (the scene's signal
  cancels) or one is the other times a factor (a lost light, a wrong weight: the signal cancels
  again), so se = sqrt(sum residual^2 / (B - 1) / B) / mean o_b, on B - 1 degrees of freedom.
  Blocks of BLOCK px are wider than any correlation a method puts between pixels (the spatial
  radius at the batch's sizes), so they count as independent.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

from core.rec709 import REC709

from .significance import Difference, two_sided_p

BLOCK = 8


def _block_means(img: np.ndarray, block: int) -> np.ndarray:
    h, w = img.shape[0] // block * block, img.shape[1] // block * block
    return img[:h, :w].reshape(h // block, block, w // block, block).mean(axis=(1, 3)).ravel()


def mean_difference(
    new_rgb: np.ndarray,
    old_rgb: np.ndarray,
    new_var: np.ndarray | None = None,
    old_var: np.ndarray | None = None,
    block: int = BLOCK,
) -> Difference:
    """(mean lum(new) - mean lum(old)) / mean lum(old), as a Difference whose `seeds` counts
    the independent units behind its standard error (pixels' var channels: many; else blocks)."""
    lum_new = np.asarray(new_rgb, np.float64) @ REC709
    lum_old = np.asarray(old_rgb, np.float64) @ REC709
    scale = float(lum_old.mean())
    if not scale > 0:
        return Difference(float("nan"), float("nan"), 0, float("nan"))
    mean = float(lum_new.mean() - lum_old.mean()) / scale
    if new_var is not None and old_var is not None:
        var = (np.asarray(new_var, np.float64) @ REC709**2).sum() + (np.asarray(old_var, np.float64) @ REC709**2).sum()
        se, units = math.sqrt(var) / lum_old.size / scale, lum_old.size
    else:
        b = max(1, min(block, *lum_old.shape))
        new_b, old_b = _block_means(lum_new, b), _block_means(lum_old, b)
        if len(old_b) < 2:
            return Difference(mean, float("nan"), 1, float("nan"))
        # the ratio estimator's residuals: a change by a factor leaves only the noise in them
        ratio = new_b.sum() / old_b.sum()
        residual = new_b - ratio * old_b
        se = float(math.sqrt((residual**2).sum() / (len(old_b) - 1) / len(old_b))) / float(old_b.mean())
        units = len(old_b)
    return Difference(mean, se, units, two_sided_p(mean, se, units - 1))


def beyond_margin_p(d: Difference, margin: float) -> float:
    """p of "|true difference| <= margin" against "> margin" (one-sided, at the nearer bound):
    small where the difference is significantly larger than the margin."""
    if d.seeds < 2 or not math.isfinite(d.stderr):
        return float("nan")
    if d.stderr == 0.0:
        return 0.0 if abs(d.mean) > margin else 1.0
    return float(stats.t.sf((abs(d.mean) - margin) / d.stderr, d.df))
