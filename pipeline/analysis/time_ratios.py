"""Time ratios a batch can stand behind. A batch renders each seed's methods back to back
(pipeline/batch/jobs.py seed_major), so the two jobs of a ratio saw the machine in the same
minute; the ratio is taken seed by seed from those pairs,

    r_s = ms_frame(a, seed s) / ms_frame(b, seed s)    (ms_frame: a job's median steady frame)

and the figure is the median of the r_s with the distribution-free interval of that median
(pipeline/analysis/timing.py median_interval: order statistics, whatever the distribution; with
fewer than 6 seeds it is [min, max] at its stated coverage, 1 - 2^(1-n)). A ratio of the two
methods' mean times instead carries every drift between the first seed and the last onto the
method that ran later.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .timing import CONFIDENCE, Interval, median_interval

BASELINE = "restir"  # the method every other one is timed against in the report's table
COLUMN = "ms_frame"


def per_seed_ratios(rows: pd.DataFrame, numerator: str, denominator: str, column: str = COLUMN) -> dict[int, float]:
    """{seed: column(numerator) / column(denominator)} over the seeds both methods have, from
    `rows` of one scene, backend and parameter set (one row a job)."""
    if column not in rows:
        return {}

    def by_seed(method: str) -> dict[int, float]:
        hit = rows[rows.method == method]
        return {int(s): float(v) for s, v in zip(hit.seed, hit[column]) if np.isfinite(v) and v > 0}

    a, b = by_seed(numerator), by_seed(denominator)
    return {s: a[s] / b[s] for s in sorted(set(a) & set(b))}


def time_ratio(rows: pd.DataFrame, numerator: str, denominator: str, column: str = COLUMN) -> Interval:
    """The median of the per-seed ratios with its interval (n = 0: NaN)."""
    return median_interval(per_seed_ratios(rows, numerator, denominator, column).values())


def text(iv: Interval | None, digits: int = 3) -> str:
    """`0.981 [0.952, 1.013]`, the coverage named where it is not 95%; '–' without seeds."""
    if iv is None or iv.n == 0:
        return "–"
    head = f"{iv.median:.{digits}f}"
    if iv.n == 1:
        return f"{head} (1 seed: no interval)"
    tail = "" if iv.coverage >= CONFIDENCE else f" ({100 * iv.coverage:.0f}% coverage, {iv.n} seeds)"
    return f"{head} [{iv.lo:.{digits}f}, {iv.hi:.{digits}f}]{tail}"


def ratio_table(wide: pd.DataFrame, params: str, baseline: str = BASELINE) -> list[dict]:
    """Per backend and scene (at the parameter set `params`, a JSON string), every method's time
    ratio to `baseline`: [{backend, scene, method, baseline, ratio (Interval), seeds}]."""
    w = wide[(wide.status == "ok") & (wide.params == params) & (wide.method != "reference")]
    out = []
    for (backend, scene), g in w.groupby(["backend", "scene"], sort=True):
        if baseline not in set(g.method):
            continue
        for method in sorted(set(g.method) - {baseline}):
            iv = time_ratio(g, method, baseline)
            if iv.n:
                out.append({"backend": backend, "scene": scene, "method": method, "baseline": baseline, "ratio": iv})
    return out
