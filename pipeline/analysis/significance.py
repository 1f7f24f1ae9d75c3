"""Is a difference between two methods real, or seed noise? The report's verdicts ask it of
per-seed scores: the same seeds rendered with both methods form pairs (a paired design: the
methods share the seed's random streams, so the per-seed difference varies less than either
score), and a two-sided Student t-test on the per-seed differences says whether their mean is
distinguishable from 0. A one-sample form tests a single method's score against 0 (e.g.
Bitterli's darkening: the mean error below 0).

Four questions, each with its own error rate:
- a difference ("below", "darkens"): the two-sided p; many of them are decided together with
  Benjamini-Hochberg (`bh_adjusted`), which bounds the expected share of false claims among
  those called significant (the false discovery rate) at ALPHA;
- an equality ("no bias"): two one-sided tests (TOST) against a stated margin: significant means
  the mean lies inside +-margin (a 1 - 2 alpha interval inside it), which not rejecting a
  difference never shows;
- a difference beyond a margin ("disagrees"): `beyond_p`, the p of "|mean| <= margin", so a
  difference inside the margin is never called a disagreement;
- how large an effect the seeds could have seen: `mde`, the true mean the two-sided test at
  ALPHA detects with POWER (the non-central t, with the measured standard error).

With one seed there is no spread to test against: the difference is reported, untested. Seeds
are the independent unit; frames of one sequence are not (temporal reuse correlates them), so
each seed contributes the mean over its steady frames.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import optimize, stats

ALPHA = 0.05
POWER = 0.80


@dataclass(frozen=True)
class Difference:
    mean: float  # mean over seeds of a - b (or of a)
    stderr: float  # its standard error; NaN with one seed
    seeds: int
    p: float  # two-sided p-value of "the mean is 0"; NaN with one seed

    @property
    def df(self) -> int:
        return self.seeds - 1

    def state(self, alpha: float = ALPHA) -> str:
        """ "lower" / "higher" (significant at alpha), "inconclusive", or "untested" (one seed)."""
        if self.seeds < 2 or not math.isfinite(self.p):
            return "untested" if self.mean != 0 else "inconclusive"
        if self.p >= alpha:
            return "inconclusive"
        return "lower" if self.mean < 0 else "higher"

    def with_common_error(self, variance: float) -> Difference:
        """The same mean with the variance of an error shared by every seed added (e.g. the
        reference's own noise, from its var channel, when every seed is scored against it)."""
        if self.seeds < 2:
            return self
        se = math.sqrt(self.stderr**2 + variance)
        p = float(2 * stats.t.sf(abs(self.mean) / se, self.df)) if se > 0 else (0.0 if self.mean else 1.0)
        return Difference(self.mean, se, self.seeds, p)

    def interval(self, level: float = 0.95) -> tuple[float, float]:
        """The two-sided t interval of the mean; (NaN, NaN) with one seed."""
        if self.seeds < 2:
            return (float("nan"), float("nan"))
        half = float(stats.t.ppf(0.5 + level / 2, self.df)) * self.stderr
        return (self.mean - half, self.mean + half)

    def tost_p(self, margin: float) -> float:
        """p of "|true mean| >= margin" (TOST): below alpha, the mean is within +-margin."""
        if self.seeds < 2:
            return float("nan")
        if self.stderr == 0.0:
            return 0.0 if abs(self.mean) < margin else 1.0
        above = stats.t.sf((self.mean + margin) / self.stderr, self.df)  # H0: mean <= -margin
        below = stats.t.cdf((self.mean - margin) / self.stderr, self.df)  # H0: mean >= +margin
        return float(max(above, below))

    def beyond_p(self, margin: float) -> float:
        """p of "|true mean| <= margin": below alpha, the mean lies outside +-margin (a difference
        larger than the margin is shown). The chance of a |mean| at least this far out is largest
        at a true mean of +-margin, so both tails are taken there."""
        if self.seeds < 2:
            return float("nan")
        a = abs(self.mean)
        if self.stderr == 0.0:
            return 0.0 if a > margin else 1.0
        far = stats.t.sf((a - margin) / self.stderr, self.df) + stats.t.cdf((-a - margin) / self.stderr, self.df)
        return float(min(1.0, far))

    def mde(self, alpha: float = ALPHA, power: float = POWER) -> float:
        return minimum_detectable_effect(self.stderr, self.df, alpha, power)

    def describe(self, unit: float = 100.0, suffix: str = " pp", units: str = "seeds") -> str:
        """'-24.0 pp [-30.1, -17.9] (95% CI, 8 seeds, p = 0.0026)'; '... (1 seed, untested)';
        `units` names what `seeds` counts where it is not seeds (an image's pixels or blocks)."""
        x = self.mean * unit
        # as many decimals as the interval's (two) below 1, so "+0.07 [+0.05, +0.09]" not "+0.1 [...]"
        head = (
            f"{x:+.1f}{suffix}"
            if abs(x) >= 1 or x == 0
            else (f"{x:+.2f}{suffix}" if abs(x) >= 0.005 else f"{x:+.2g}{suffix}")
        )
        if self.seeds < 2:
            return f"{head} (1 seed, untested)"
        lo, hi = self.interval()
        # a p that was never computed is said so, never printed as "p = nan"
        test = f"p = {self.p:.2g}" if math.isfinite(self.p) else "untested"
        return f"{head} [{lo * unit:+.2f}, {hi * unit:+.2f}] (95% CI, {self.seeds} {units}, {test})"


def minimum_detectable_effect(stderr: float, df: int, alpha: float = ALPHA, power: float = POWER) -> float:
    """The true mean a two-sided t-test at alpha rejects with probability `power`, for a mean
    whose standard error is `stderr` on df degrees of freedom: solves
    P(|T| > t_{1-alpha/2}) = power for T ~ non-central t(df, mde / stderr). inf below 1 df."""
    if df < 1 or not math.isfinite(stderr):
        return float("inf")
    if stderr == 0.0:
        return 0.0
    crit = stats.t.ppf(1 - alpha / 2, df)

    def shortfall(nc: float) -> float:
        # scipy's far tail turns NaN at large nc, where it is ~0 anyway
        upper, lower = (float(np.nan_to_num(v)) for v in (stats.nct.sf(crit, df, nc), stats.nct.cdf(-crit, df, nc)))
        return upper + lower - power

    hi = crit + 2.0
    while shortfall(hi) < 0:  # power rises with nc: widen until it brackets
        hi *= 1.5
    nc = optimize.brentq(shortfall, 0.0, hi, xtol=1e-10)
    return float(nc * stderr)


def bh_adjusted(p: Sequence[float]) -> list[float]:
    """Benjamini-Hochberg adjusted p-values (q-values): reject where q <= the chosen FDR. NaN
    entries (untested) stay NaN and are not counted among the hypotheses."""
    pv = np.asarray(p, float)
    out = np.full(pv.shape, np.nan)
    finite = np.flatnonzero(np.isfinite(pv))
    m = len(finite)
    if m == 0:
        return out.tolist()
    order = finite[np.argsort(pv[finite], kind="stable")]
    scaled = pv[order] * m / np.arange(1, m + 1)
    out[order] = np.minimum(np.minimum.accumulate(scaled[::-1])[::-1], 1.0)
    return out.tolist()


def two_sided_p(mean: float, se: float, df: int) -> float:
    """The two-sided t-test's p of "the true mean is 0" for a mean with standard error se on df
    degrees of freedom; with se 0 the mean is certain: 0 unless it is 0."""
    if se == 0.0:
        return 0.0 if mean != 0 else 1.0
    return float(2 * stats.t.sf(abs(mean) / se, df=df))


def _test(d: np.ndarray) -> Difference:
    n = len(d)
    mean = float(d.mean()) if n else float("nan")
    if n < 2:
        return Difference(mean, float("nan"), n, float("nan"))
    se = float(d.std(ddof=1) / math.sqrt(n))  # 0: every seed the same difference
    return Difference(mean, se, n, two_sided_p(mean, se, n - 1))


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
