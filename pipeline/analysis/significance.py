"""Is a difference between two methods real, or seed noise? The report's verdicts ask it of
per-seed scores: the same seeds rendered with both methods form pairs (a paired design: the
methods share the seed's random streams, so the per-seed difference varies less than either
score), and a two-sided Student t-test on the per-seed differences says whether their mean is
distinguishable from 0. A one-sample form tests a single method's score against 0 (e.g.
Bitterli's darkening: the mean error below 0).

With one seed there is no spread to test against: the difference is reported, untested. Seeds
are the independent unit; frames of one sequence are not (temporal reuse correlates them), so
each seed contributes the mean over its steady frames.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from collections.abc import Mapping

import numpy as np
from scipy import stats

ALPHA = 0.05


@dataclass(frozen=True)
class Difference:
    mean: float      # mean over seeds of a - b (or of a)
    stderr: float    # its standard error; NaN with one seed
    seeds: int
    p: float         # two-sided p-value of "the mean is 0"; NaN with one seed

    def state(self, alpha: float = ALPHA) -> str:
        """"lower" / "higher" (significant at alpha), "inconclusive", or "untested" (one seed)."""
        if self.seeds < 2 or not math.isfinite(self.p):
            return "untested" if self.mean != 0 else "inconclusive"
        if self.p >= alpha:
            return "inconclusive"
        return "lower" if self.mean < 0 else "higher"

    def describe(self, unit: float = 100.0, suffix: str = " pp") -> str:
        """'-24.0 pp ± 1.4 (2 seeds, p = 0.026)'; '... (1 seed, untested)'."""
        head = f"{self.mean * unit:+.1f}{suffix}"
        if self.seeds < 2:
            return f"{head} (1 seed, untested)"
        return f"{head} ± {self.stderr * unit:.1f} ({self.seeds} seeds, p = {self.p:.2g})"


def _test(d: np.ndarray) -> Difference:
    n = len(d)
    mean = float(d.mean()) if n else float("nan")
    if n < 2:
        return Difference(mean, float("nan"), n, float("nan"))
    se = float(d.std(ddof=1) / math.sqrt(n))
    if se == 0.0:   # every seed the same difference: certain, unless it is 0
        return Difference(mean, 0.0, n, 0.0 if mean != 0 else 1.0)
    p = float(2 * stats.t.sf(abs(mean) / se, df=n - 1))
    return Difference(mean, se, n, p)


def paired_difference(a: Mapping[int, float], b: Mapping[int, float]) -> Difference | None:
    """a - b over the seeds both have (finite values only); None when they share none."""
    seeds = sorted(s for s in set(a) & set(b) if np.isfinite(a[s]) and np.isfinite(b[s]))
    if not seeds:
        return None
    return _test(np.array([a[s] - b[s] for s in seeds], float))


def one_sample(a: Mapping[int, float]) -> Difference | None:
    """a against 0 over its seeds (finite values only); None when there is none."""
    values = np.array([v for v in a.values() if np.isfinite(v)], float)
    return _test(values) if len(values) else None
