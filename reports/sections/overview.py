"""Overview: scene x method x backend table (RMSPE, bias, FLIP, ms, rays/pixel) and verdicts."""
from __future__ import annotations

import json

import numpy as np

from ..context import DEFAULT_PARAMS

COLUMNS = [("rmspe", "RMSPE", "pct"), ("bv.bias", "bias (seeds)", "pct"), ("rel_mean_error", "mean error", "pct"),
           ("flip", "FLIP", "f3"), ("leak", "colour leak", "pct"), ("temporal_delay.subframe", "delay (frames)", "f2"),
           ("ms_frame", "ms/frame", "f2"), ("rays_per_pixel", "rays/pixel", "f2"), ("xref.rmspe", "vs embree", "pct")]

# (better, than, metric, what it means): verdicts of METHODS.md's "facts worth a test"
COMPARISONS = [("tokuyoshi2024", "wyman2021", "rmspe", "in RMSPE at equal rays"),
               ("tokuyoshi2024", "restir", "rmspe", "in RMSPE"),
               ("tokuyoshi2024-rgb", "tokuyoshi2024", "abs_leak", "in colour leak"),
               ("tokuyoshi2024+bitterli2020", "tokuyoshi2024", "abs_leak", "in colour leak")]


def fmt(value, kind: str) -> str:
    if value is None or not np.isfinite(value):
        return "–"
    return {"pct": f"{100 * value:.1f}%", "f3": f"{value:.3f}", "f2": f"{value:.2f}", "f1": f"{value:.0f}"}[kind]


def params_label(params: str) -> str:
    """Only the parameters that differ from the defaults."""
    default, given = json.loads(DEFAULT_PARAMS), json.loads(params)
    diff = {k: v for k, v in given.items() if default.get(k) != v}
    return ", ".join(f"{k}={v}" for k, v in sorted(diff.items())) or "defaults"


def summary_rows(ctx):
    """Mean over seeds of each (scene, backend, method, params) of ok jobs."""
    w = ctx.wide[ctx.wide.status == "ok"].copy()
    if w.empty:
        return w
    job_columns = {"key", "job_key", "run_id", "seed", "frames", "cached"}
    cols = [c for c in w.columns if c not in job_columns and w[c].dtype.kind in "fi"]
    if "leak" in w:
        w["abs_leak"] = w["leak"].abs()
        cols.append("abs_leak")
    return w.groupby(["scene", "backend", "method", "params"], as_index=False)[cols].mean(numeric_only=True)


def verdicts(rows) -> list[dict]:
    out = []
    if rows.empty:
        return out
    for (scene, backend, params), g in rows.groupby(["scene", "backend", "params"]):
        by = g.set_index("method")
        for better, than, metric, what in COMPARISONS:
            if better in by.index and than in by.index and metric in by:
                a, b = by.loc[better, metric], by.loc[than, metric]
                if np.isfinite(a) and np.isfinite(b):
                    word = "below" if a < b else "NOT below"
                    out.append({"scene": scene, "backend": backend, "ok": bool(a < b),
                                "text": f"{better} {word} {than} {what} ({fmt(a, 'pct')} vs {fmt(b, 'pct')}; "
                                        f"{params_label(params)})"})
        if "bitterli2020" in by.index and "rel_mean_error" in by:
            e = by.loc["bitterli2020", "rel_mean_error"]
            if np.isfinite(e):
                out.append({"scene": scene, "backend": backend, "ok": bool(e < 0),
                            "text": f"bitterli2020 {'darkens' if e < 0 else 'does NOT darken'} "
                                    f"(mean error {fmt(e, 'pct')}; {params_label(params)})"})
    return out


def build(ctx) -> dict:
    rows = summary_rows(ctx)
    table = []
    for r in rows.to_dict("records") if not rows.empty else []:
        table.append({"scene": r["scene"], "backend": r["backend"], "method": r["method"],
                      "params": params_label(r["params"]),
                      "cells": [fmt(r.get(c), kind) for c, _, kind in COLUMNS]})
    counts = ctx.jobs.status.value_counts().to_dict()
    not_ok = ctx.jobs[ctx.jobs.status != "ok"][["scene", "backend", "method", "seed", "status", "reason"]]
    return {"headers": [h for _, h, _ in COLUMNS], "rows": table, "verdicts": verdicts(rows),
            "counts": counts, "not_ok": not_ok.to_dict("records"), "problems": ctx.store.problems(ctx.run_id)}
