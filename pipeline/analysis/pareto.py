"""What accuracy costs: Pareto fronts, the cheapest setting that reaches an error, and the
equal-time / equal-error comparisons the ReSTIR papers report.

Every function takes a DataFrame with one row per (method, params) setting and the columns
method, params, rmspe, flip, ms_frame, rays_per_pixel (extra columns ride along). Lower is
better for every error and every cost. Rows with a NaN in the columns a function compares are
left out of it, never counted as a win.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

COSTS = ("ms_frame", "rays_per_pixel")
ERRORS = ("rmspe", "flip")


def finite_rows(df: pd.DataFrame, *cols: str) -> pd.DataFrame:
    """The rows with a finite number in every one of cols."""
    ok = np.ones(len(df), bool)
    for c in cols:
        ok &= np.isfinite(pd.to_numeric(df[c], errors="coerce").to_numpy(float))
    return df[ok]


def pareto_mask(df: pd.DataFrame, cost: str = "ms_frame", error: str = "rmspe") -> pd.Series:
    """True for the rows no other row dominates (cost <= and error <= with one strictly <).

    Exact ties are all kept: two settings with the same cost and error are both optimal."""
    mask = pd.Series(False, index=df.index)
    pts = finite_rows(df, cost, error)
    c, e = pts[cost].to_numpy(float), pts[error].to_numpy(float)
    for i, idx in enumerate(pts.index):
        dominated = (c <= c[i]) & (e <= e[i]) & ((c < c[i]) | (e < e[i]))
        mask[idx] = not dominated.any()
    return mask


def pareto_front(df: pd.DataFrame, cost: str = "ms_frame", error: str = "rmspe") -> pd.DataFrame:
    """The non-dominated rows, cheapest first (the front as a line from cheap to accurate)."""
    return df[pareto_mask(df, cost, error)].sort_values([cost, error])


def choose_targets(errors, n: int = 3) -> list[float]:
    """n error targets evenly inside the achieved range (min..max, ends left out), rounded to
    two significant digits, so that each is reached by some settings and missed by others.
    Evenly in value, not by quantile: settings cluster (several methods at one error level),
    and quantiles would put every target inside the cluster."""
    e = np.asarray([v for v in errors if np.isfinite(v)], float)
    if e.size == 0:
        return []
    qs = np.linspace(e.min(), e.max(), n + 2)[1:-1]
    out = []
    for q in qs:
        digits = 1 - int(math.floor(math.log10(abs(q)))) if q > 0 else 2
        r = round(float(q), digits)
        if r not in out:
            out.append(r)
    return sorted(out, reverse=True)  # easiest target first


def cheapest_for_targets(df: pd.DataFrame, targets, cost: str = "ms_frame", error: str = "rmspe") -> pd.DataFrame:
    """Per target error: the cheapest row whose error <= target (ties: the lower error).
    A target no row reaches gets a row with method None and NaN cost."""
    pts = finite_rows(df, cost, error)
    rows = []
    for t in targets:
        ok = pts[pts[error] <= t].sort_values([cost, error])
        if ok.empty:
            rows.append({"target": t, "method": None, "params": None, error: np.nan, cost: np.nan})
        else:
            r = ok.iloc[0]
            rows.append(
                {
                    "target": t,
                    "method": r["method"],
                    "params": r["params"],
                    error: float(r[error]),
                    cost: float(r[cost]),
                }
            )
    return pd.DataFrame(rows, columns=["target", "method", "params", error, cost])


def anchor_row(df: pd.DataFrame, method: str, params) -> pd.Series | None:
    """The row of one setting (the comparisons' anchor, e.g. tokuyoshi2024 at defaults)."""
    hit = df[(df["method"] == method) & (df["params"] == params)]
    return hit.iloc[0] if len(hit) else None


def equal_time(
    df: pd.DataFrame, anchor: pd.Series, cost: str = "ms_frame", error: str = "rmspe", tolerance: float = 0.10
) -> pd.DataFrame:
    """Per method: its lowest error among settings whose cost is within +-tolerance of the
    anchor's (the papers' equal-time comparison). Methods with no setting in the window get NaN."""
    pts = finite_rows(df, cost, error)
    lo, hi = anchor[cost] * (1 - tolerance), anchor[cost] * (1 + tolerance)
    rows = []
    for method, g in pts.groupby("method", sort=True):
        w = g[(g[cost] >= lo) & (g[cost] <= hi)].sort_values([error, cost])
        if w.empty:
            rows.append({"method": method, "params": None, error: np.nan, cost: np.nan, "error_ratio": np.nan})
        else:
            r = w.iloc[0]
            rows.append(
                {
                    "method": method,
                    "params": r["params"],
                    error: float(r[error]),
                    cost: float(r[cost]),
                    "error_ratio": float(r[error] / anchor[error]) if anchor[error] > 0 else np.nan,
                }
            )
    return pd.DataFrame(rows, columns=["method", "params", error, cost, "error_ratio"])


def equal_error(
    df: pd.DataFrame, anchor: pd.Series, cost: str = "ms_frame", error: str = "rmspe", tolerance: float = 0.10
) -> pd.DataFrame:
    """Per method: its cheapest setting whose error is at most the anchor's error x (1 +
    tolerance) (the papers' equal-quality comparison), with the cost ratio to the anchor.
    Methods that never get that low get NaN: no amount of this sweep's budget buys it."""
    pts = finite_rows(df, cost, error)
    limit = anchor[error] * (1 + tolerance)
    rows = []
    for method, g in pts.groupby("method", sort=True):
        w = g[g[error] <= limit].sort_values([cost, error])
        if w.empty:
            rows.append({"method": method, "params": None, error: np.nan, cost: np.nan, "cost_ratio": np.nan})
        else:
            r = w.iloc[0]
            rows.append(
                {
                    "method": method,
                    "params": r["params"],
                    error: float(r[error]),
                    cost: float(r[cost]),
                    "cost_ratio": float(r[cost] / anchor[cost]) if anchor[cost] > 0 else np.nan,
                }
            )
    return pd.DataFrame(rows, columns=["method", "params", error, cost, "cost_ratio"])
