"""Seed intervals for the report's matrices and plots: the mean over seeds and the half-width of
its two-sided 95 % Student t interval, the interval the verdicts state
(pipeline.analysis.significance.one_sample). Seeds are the independent unit; with one seed
there is no spread, so the half-width is NaN and a plot draws no bar (and says so)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from pipeline.analysis.significance import one_sample

SUFFIX = "_ci95"  # summary column of a metric's half-width: rmspe -> rmspe_ci95
METRICS = ("rmspe", "flip", "rel_mean_error", "leak")  # the accuracy metrics plots draw


def _finite(values) -> list[float]:
    out = []
    for x in values:
        try:
            if x is not None and math.isfinite(float(x)):
                out.append(float(x))
        except (TypeError, ValueError):
            continue
    return out


def interval(values) -> tuple[float, float]:
    """(mean, half-width of the 95 % t interval); (nan, nan) without values, (mean, nan) with one."""
    d = one_sample(dict(enumerate(_finite(values))))
    if d is None:
        return math.nan, math.nan
    lo, hi = d.interval()
    return d.mean, (hi - lo) / 2


def half_widths(wide: pd.DataFrame, keys: list[str], metrics=METRICS) -> pd.DataFrame:
    """Per group of `keys`: `<metric>_ci95` for each metric present and `seeds` (finite rows)."""
    present = [m for m in metrics if m in wide]
    records = []
    for key, g in wide.groupby(keys):
        rec = dict(zip(keys, key if isinstance(key, tuple) else (key,)))
        rec["seeds"] = int(g["seed"].nunique()) if "seed" in g else len(g)
        for m in present:
            rec[m + SUFFIX] = interval(g[m])[1]
        records.append(rec)
    return pd.DataFrame.from_records(records, columns=[*keys, "seeds", *(m + SUFFIX for m in present)])


def errors(rows: pd.DataFrame, metric: str, scale: float = 1.0) -> np.ndarray | None:
    """The y half-widths for rows (NaN: no bar for that point), or None where none has a bar."""
    col = metric + SUFFIX
    if col not in rows:
        return None
    e = scale * rows[col].to_numpy(float)
    return e if np.isfinite(e).any() else None


def note(seeds, with_bar) -> str:
    """The caption of a plot's bars: `seeds` per point, `with_bar` per point whether it has one."""
    seeds, with_bar = sorted({int(n) for n in seeds}), list(with_bar)
    if not any(with_bar):
        return "one seed per point: no seed interval to draw"
    over = f"{seeds[0]}" if len(seeds) == 1 else f"{seeds[0]}–{seeds[-1]}"
    text = f"bars: 95 % t interval of the mean over {over} seeds"
    return text + ("; points with one seed have none" if not all(with_bar) else "")


def caption(rows: pd.DataFrame, metric: str) -> str:
    col = metric + SUFFIX
    if col not in rows or rows.empty:
        return ""
    return note(rows["seeds"], np.isfinite(rows[col].to_numpy(float)))
