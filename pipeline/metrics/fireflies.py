"""Fireflies as a measured quantity: the share of a frame's squared relative error (RMSPE's sum,
pipeline/metrics/rmspe.py) that its top TOP_SHARE of scored pixels carry, and the RMSPE without
them. At 1920x1080 a cluster of a few hundred pixels can carry 99.999% of the squared error
(issue 28): the plain RMSPE then measures those pixels, not the method, and a report that shows
it alone misleads. A share of at least FLAG marks the RMSPE as ruled by a handful of pixels.

For n scored pixels the top k = max(1, floor(TOP_SHARE * n)) squared errors are the fireflies
(0.01%: 5 pixels at 320x180, 207 at 1920x1080):

    firefly_share = sum of the k largest e^2 / sum of all e^2
    rmspe.trimmed = sqrt(sum of the other n - k e^2 / (n - k))
"""

from __future__ import annotations

import numpy as np

from .rmspe import scored_relative_errors

TOP_SHARE = 1e-4  # the share of scored pixels counted as fireflies: the top 0.01%
FLAG = 0.5  # a firefly share from which the RMSPE is flagged: half its squared error in 0.01% of pixels


def top_count(n: int, share: float = TOP_SHARE) -> int:
    """How many of n scored pixels are the top `share` (at least one where share > 0)."""
    return max(1, int(share * n)) if share > 0 else 0


def fireflies(image: np.ndarray, reference: np.ndarray, share: float = TOP_SHARE) -> dict[str, float]:
    """{"firefly_share", "rmspe.trimmed"} of two luminance planes (NaN without scored pixels;
    a share of NaN where the squared error is zero: nothing to share)."""
    sq = scored_relative_errors(image, reference) ** 2
    n = sq.size
    if n == 0:
        return {"firefly_share": float("nan"), "rmspe.trimmed": float("nan")}
    k = top_count(n, share)
    parted = np.partition(sq, n - k) if k else sq  # the k largest at the end, in O(n)
    top, rest = float(parted[n - k :].sum()), float(parted[: n - k].sum())
    total = top + rest
    return {
        "firefly_share": top / total if total > 0 else float("nan"),
        "rmspe.trimmed": float(np.sqrt(rest / (n - k))) if n > k else float("nan"),
    }


def ruled_by_fireflies(share: float) -> bool:
    return bool(np.isfinite(share) and share >= FLAG)
