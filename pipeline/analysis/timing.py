"""Timings a user can trust on a shared machine: repeats interleaved (A B A B ...) so that a
slow minute of the machine hits every setting alike, each figure the median of its samples with
a distribution-free 95% interval of that median, and a figure whose interval is wider than 10%
of the median marked noisy.

The interval is the order-statistic (binomial) one: for n sorted samples x_(1) <= ... <= x_(n),
[x_(k), x_(n+1-k)] covers the population median with probability
P(k <= B <= n-k), B ~ Binomial(n, 1/2), whatever the distribution; k is the largest rank with
that probability >= 95%. With fewer than 6 samples no k reaches 95%; the interval is then
[min, max] and its true coverage (1 - 2^(1-n)) is reported with it.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import TypeVar

import numpy as np

T = TypeVar("T")

CONFIDENCE = 0.95
NOISY = 0.10  # an interval wider than this share of the median marks the figure noisy


@dataclass(frozen=True)
class Interval:
    median: float
    lo: float
    hi: float
    n: int
    coverage: float  # the interval's actual coverage of the median (>= CONFIDENCE when n >= 6)

    @property
    def width_share(self) -> float:
        return (self.hi - self.lo) / self.median if self.median > 0 else math.inf

    @property
    def noisy(self) -> bool:
        return self.n < 2 or not self.width_share <= NOISY

    def text(self, spec: str = ".2f") -> str:
        """`12.30 [11.90, 12.80]`, with ` noisy` when it is."""
        s = f"{format(self.median, spec)} [{format(self.lo, spec)}, {format(self.hi, spec)}]"
        return s + (" noisy" if self.noisy else "")


def _coverage(n: int, k: int) -> float:
    """P(k <= B <= n - k) for B ~ Binomial(n, 1/2)."""
    return sum(math.comb(n, i) for i in range(k, n - k + 1)) / 2.0**n


def median_interval(samples: Iterable[float], confidence: float = CONFIDENCE) -> Interval:
    x = np.sort(np.asarray([s for s in samples if np.isfinite(s)], float))
    n = len(x)
    if n == 0:
        return Interval(math.nan, math.nan, math.nan, 0, 0.0)
    k = 1
    while k + 1 <= n // 2 and _coverage(n, k + 1) >= confidence:
        k += 1
    return Interval(float(np.median(x)), float(x[k - 1]), float(x[n - k]), n, _coverage(n, k) if n > 1 else 0.0)


def interleaved(cases: list[T], repeats: int) -> Iterator[tuple[int, T]]:
    """(repeat, case) in the order A B C A B C ...: every case once per repeat."""
    for r in range(repeats):
        for case in cases:
            yield r, case
