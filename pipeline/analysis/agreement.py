"""Does a backend reproduce the cross-reference backend? The claims of docs/spec.md are decided
on one backend (verdicts.py); every other backend gets agreement verdicts instead: per (scene,
backend, params) group, "agrees with <cross-reference> in mean luminance" and "... in RMSPE", each
an equivalence test on the seed-paired differences of every method the two groups share.

The backends share the random streams, so the same seed on two backends is one estimate computed
twice: the paired difference is the implementations' difference, with little seed noise. Both
sides are scored against the cross-reference backend's own reference (pipeline/batch/evaluate.py):
- luminance: `xref.rel_mean_error` (the last frame's whole-image mean against it, a fraction of its
  mean) on both, this backend's less the cross-reference's; margin LUMINANCE_MARGIN, as the claims'
  "no bias";
- RMSPE: this backend's `xref.rmspe` over the cross-reference's `rmspe` (the same reference and
  frames), less 1; margin RMSPE_MARGIN.

A group agrees when every method does: an intersection-union test, whose p is the largest of the
methods' TOST p (valid at the level of each, no correction needed). It disagrees when some method
differs by more than the margin: a union of the methods' beyond-margin tests, Bonferroni-corrected
(the smallest p times the number of methods). Both p-values join the matrix's Benjamini-Hochberg
family with the claims'.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from .significance import Difference, paired_difference

# The claims' "no bias" margin: a backend whose mean luminance is within it of the
# cross-reference's is below what a viewer sees and what the luminance claims resolve.
LUMINANCE_MARGIN = 0.005
# 5% of the cross-reference's RMSPE: below the seed-to-seed spread of one job's RMSPE in the
# default batch (its median coefficient of variation over seeds is 4-13%), so a reader comparing
# single runs could not tell; the RMSPE orderings decided on the cross-reference are 10-57% apart
# (all but many_lights' 1-2%, which an agreement at 5% does not carry over).
RMSPE_MARGIN = 0.05


@dataclass(frozen=True)
class Metric:
    name: str  # what the claim says: "mean luminance", "RMSPE"
    mine: str  # this backend's column
    theirs: str  # the cross-reference backend's column
    relative: bool  # mine / theirs - 1 (else mine - theirs)
    margin: float


METRICS = [
    Metric("mean luminance", "xref.rel_mean_error", "xref.rel_mean_error", False, LUMINANCE_MARGIN),
    Metric("RMSPE", "xref.rmspe", "rmspe", True, RMSPE_MARGIN),
]


@dataclass(frozen=True)
class GroupTest:
    """One agreement verdict's numbers: per method its Difference, the group's two p-values."""

    per_method: dict[str, Difference]
    p_equal: float  # intersection-union: the largest TOST p
    p_beyond: float  # union: Bonferroni over the methods' beyond-margin p
    worst: str  # the method furthest from 0 relative to its interval (what the verdict shows)

    @property
    def seeds(self) -> int:
        return min(d.seeds for d in self.per_method.values())

    def mde(self, alpha: float) -> float:
        return max(d.mde(alpha) for d in self.per_method.values())


def _values(g: pd.DataFrame, method: str, column: str) -> dict[int, float]:
    rows = g[g.method == method]
    if column not in rows:
        return {}
    return {int(s): float(v) for s, v in zip(rows.seed, pd.to_numeric(rows[column], errors="coerce"))}


def method_difference(mine: pd.DataFrame, theirs: pd.DataFrame, method: str, metric: Metric) -> Difference | None:
    a, b = _values(mine, method, metric.mine), _values(theirs, method, metric.theirs)
    if metric.relative:
        shared = [s for s in set(a) & set(b) if np.isfinite(a[s]) and np.isfinite(b[s]) and b[s] > 0]
        return paired_difference({s: a[s] / b[s] for s in shared}, {s: 1.0 for s in shared})
    return paired_difference(a, b)


def group_test(mine: pd.DataFrame, theirs: pd.DataFrame, metric: Metric) -> GroupTest | None:
    """The agreement test of one metric over every method both groups ran (not the reference:
    each backend renders its own at its own spp). None where no method has 2 paired seeds."""
    methods = sorted((set(mine.method) & set(theirs.method)) - {"reference"})
    per_method = {}
    for m in methods:
        d = method_difference(mine, theirs, m, metric)
        if d is not None and d.seeds >= 2:
            per_method[m] = d
    if not per_method:
        return None
    p_equal = max(d.tost_p(metric.margin) for d in per_method.values())
    p_beyond = min(1.0, len(per_method) * min(d.beyond_p(metric.margin) for d in per_method.values()))

    def distance(d: Difference) -> float:  # how near the margin the interval's far end reaches
        lo, hi = d.interval()
        return max(abs(lo), abs(hi)) if np.isfinite(lo) else abs(d.mean)

    worst = max(per_method, key=lambda m: distance(per_method[m]))
    return GroupTest(per_method, p_equal, p_beyond, worst)
