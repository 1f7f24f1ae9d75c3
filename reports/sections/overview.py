"""Overview: scene x method x backend table (RMSPE, bias, FLIP, ms, rays/pixel: every backend's
own numbers, the claims' included) and the verdicts (pipeline/analysis/verdicts.py) as a claim x
scene table: the claims on the cross-reference backend, the other backends' agreement with it."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd

from pipeline.analysis import agreement
from pipeline.analysis.verdicts import CROSS_REFERENCE, EQUIVALENCE_MARGIN, per_seed_rows, verdict_matrix, verdicts
from pipeline.batch.sequential import design_note, verdict_alpha

from ..context import DEFAULT_PARAMS
from . import denoised, seed_intervals
from .overview_matrix import matrices, pass_bars
from .time_and_fireflies import flag as firefly_flag

COLUMNS = [
    ("rmspe", "RMSPE", "pct"),
    ("bv.bias", "bias (seeds)", "pct"),
    ("rel_mean_error", "mean error", "pct"),
    ("flip", "FLIP", "f3"),
    ("leak", "colour leak", "pct"),
    ("bv.colour_bias", "colour bias (seeds)", "pct"),
    ("temporal_delay.subframe", "delay (frames)", "f2"),
    ("ms_frame", "ms/frame", "f2"),
    ("rays_per_pixel", "rays/pixel", "f2"),
    ("rays_per_shaded_pixel", "rays/shaded px", "f2"),
    ("xref.rmspe", "vs cross-ref", "pct"),
]


def fmt(value, kind: str) -> str:
    if value is None or not np.isfinite(value):
        return "–"
    return {"pct": f"{100 * value:.1f}%", "f3": f"{value:.3f}", "f2": f"{value:.2f}", "f1": f"{value:.0f}"}[kind]


def _raw(value) -> str:
    """The number a sortable cell sorts by ('' where there is none)."""
    try:
        return repr(float(value)) if np.isfinite(value) else ""
    except (TypeError, ValueError):
        return ""


def params_label(params: str) -> str:
    """Only the parameters that differ from the defaults."""
    default, given = json.loads(DEFAULT_PARAMS), json.loads(params)
    diff = {k: v for k, v in given.items() if default.get(k) != v}
    return ", ".join(f"{k}={v}" for k, v in sorted(diff.items())) or "defaults"


SUMMARY_KEYS = ["scene", "backend", "method", "params"]


def summary_rows(ctx):
    return summary_frame(ctx.wide)


def summary_frame(wide: pd.DataFrame) -> pd.DataFrame:
    """Mean over seeds of each (scene, backend, method, params) of ok jobs, with the accuracy
    metrics' seed intervals (`<metric>_ci95`, seed_intervals) and the number of `seeds`."""
    w = wide[wide.status == "ok"].copy()
    if w.empty:
        return w
    job_columns = {"key", "job_key", "run_id", "seed", "frames", "cached"}
    cols = [c for c in w.columns if c not in job_columns and w[c].dtype.kind in "fi"]
    for prefix in ("", denoised.PREFIX):
        if prefix + "leak" in w:
            w[prefix + "abs_leak"] = w[prefix + "leak"].abs()
            cols.append(prefix + "abs_leak")
    means = w.groupby(SUMMARY_KEYS, as_index=False)[cols].mean(numeric_only=True)
    return means.merge(seed_intervals.half_widths(w, SUMMARY_KEYS), on=SUMMARY_KEYS, how="left")


def per_seed(ctx) -> pd.DataFrame:
    """One row per ok job (one seed): what the verdicts test (verdicts.per_seed_rows)."""
    return per_seed_rows(ctx.wide, ctx.scenes)


def build(ctx) -> dict:
    rows = summary_rows(ctx)
    columns = COLUMNS + denoised.table_columns(ctx.wide)  # the "after denoising" set where scored
    table = []
    for r in rows.to_dict("records") if not rows.empty else []:
        table.append(
            {
                "scene": r["scene"],
                "backend": r["backend"],
                "method": r["method"],
                "params": params_label(r["params"]),
                "cells": [fmt(r.get(c), kind) + (firefly_flag(r) if c == "rmspe" else "") for c, _, kind in columns],
                "values": [_raw(r.get(c)) for c, _, _ in columns],
            }
        )
    counts = ctx.jobs.status.value_counts().to_dict()
    not_ok = ctx.jobs[ctx.jobs.status != "ok"][["scene", "backend", "method", "seed", "status", "reason"]]
    spec = (ctx.run or {}).get("spec") or {}
    cross = spec.get("cross_reference", CROSS_REFERENCE)
    found = verdicts(per_seed(ctx), DEFAULT_PARAMS, params_label, alpha=verdict_alpha(spec), cross_reference=cross)
    return {
        "headers": [h for _, h, _ in columns],
        "denoised_from": len(COLUMNS) if len(columns) > len(COLUMNS) else None,  # its first column
        "rows": table,
        "verdicts": found,
        "verdict_matrix": verdict_matrix(found),
        "verdict_margin": fmt(EQUIVALENCE_MARGIN, "pct"),
        "agreement_margins": {
            "luminance": fmt(agreement.LUMINANCE_MARGIN, "pct"),
            "rmspe": fmt(agreement.RMSPE_MARGIN, "pct"),
        },
        "cross_reference": cross,
        "verdict_design": design_note(spec),
        "matrices": matrices(ctx),
        "pass_bars": pass_bars(ctx),
        "counts": counts,
        "not_ok": not_ok.to_dict("records"),
        "problems": ctx.store.problems(ctx.run_id),
    }
