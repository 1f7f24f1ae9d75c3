"""The overview's at-a-glance parts: per metric a scene x method matrix (lower is better for
every metric shown; the row's winner marked, a colour scale by ratio to the winner, the seed
interval on hover; accuracy on the cross-reference backend, time one matrix per backend), and
per backend x method the time per frame split by pass (stacked bars). Default parameters only: a sweep point is not "the method"."""

from __future__ import annotations

import math

import numpy as np

from pipeline.batch.evaluate import CROSS_REFERENCE_BACKEND

from ..context import DEFAULT_PARAMS
from . import denoised
from .seed_intervals import interval
from .time_and_fireflies import with_firefly_flags, with_time_ratios

METRICS = [("rmspe", "RMSPE", "pct"), ("flip", "FLIP", "f3"), ("ms_frame", "ms/frame", "f2"), *denoised.MATRIX_METRICS]
PASS_COLOURS = [
    "#4e79a7",
    "#f28e2b",
    "#59a14f",
    "#e15759",
    "#76b7b2",
    "#edc948",
    "#b07aa1",
    "#9c755f",
    "#ff9da7",
    "#bab0ac",
]


def fmt(value, kind: str) -> str:
    if value is None or not np.isfinite(value):
        return "–"
    return {"pct": f"{100 * value:.1f}%", "f3": f"{value:.3f}", "f2": f"{value:.2f}"}[kind]


def shade(ratio: float) -> str:
    """Background for a value `ratio` times the row's best: green at 1, red from 4x (log scale)."""
    if not np.isfinite(ratio):
        return "transparent"
    t = min(1.0, math.log(max(ratio, 1.0)) / math.log(4.0))
    return f"hsl({120 * (1 - t):.0f}, 60%, 85%)"


def _matrix(w, metric: str, label: str, kind: str, note: str) -> dict:
    """One scene x method matrix of `metric` over the rows `w` (one backend's)."""
    scenes, methods = sorted(w.scene.unique()), sorted(w.method.unique())
    rows = []
    for scene in scenes:
        cells = []
        for method in methods:
            m, h = interval(w[(w.scene == scene) & (w.method == method)][metric])
            cells.append(
                {
                    "method": method,
                    "value": m,
                    "text": fmt(m, kind),
                    "title": (
                        f"{fmt(m, kind)}" + (f" ± {fmt(h, kind)}" if np.isfinite(h) else "") + f" ({note})"
                        if np.isfinite(m)
                        else "not run"
                    ),
                }
            )
        finite = [c["value"] for c in cells if np.isfinite(c["value"])]
        best = min(finite) if finite else math.nan
        for c in cells:
            c["winner"] = bool(finite) and c["value"] == best
            c["style"] = (
                f"background: {shade(c['value'] / best if best > 0 else (1.0 if c['value'] == best else math.inf))}"
            )
        rows.append({"scene": scene, "cells": cells})
    return {"metric": metric, "label": label, "methods": methods, "rows": rows}


def _same(matrix: dict, rows) -> dict:
    return matrix


def matrices(ctx) -> list[dict]:
    """Accuracy (RMSPE, FLIP) on the cross-reference backend, the one that decides the claims
    and the only one FLIP is scored on (its lowest seed: cross_reference.lead_backends, run.flip_jobs);
    ms/frame on every backend, one matrix each: a CPU ray tracer's and lavapipe's milliseconds
    are not one quantity to average."""
    w = ctx.wide[(ctx.wide.status == "ok") & (ctx.wide.params == DEFAULT_PARAMS) & (ctx.wide.method != "reference")]
    cross = ((ctx.run or {}).get("spec") or {}).get("cross_reference", CROSS_REFERENCE_BACKEND)
    backends = sorted(w.backend.unique())
    accuracy = [cross] if cross in backends else backends
    out = []
    for metric, label, kind in METRICS:
        if metric not in w:
            continue
        per = backends if metric == "ms_frame" else accuracy
        for b in per:
            wb = w[w.backend == b]
            if wb[metric].notna().sum() == 0:
                continue
            note = "its lowest seed" if metric.endswith("flip") else "mean over seeds ± 95 % interval"
            matrix = _matrix(wb, metric, f"{label} ({b})", kind, f"{b}: {note}")
            out.append({"ms_frame": with_time_ratios, "rmspe": with_firefly_flags}.get(metric, _same)(matrix, wb))
    return out


def pass_bars(ctx) -> dict:
    """Per backend x method (default parameters, every scene and seed): the mean of each job's
    steady-frame median ms per pass (the store's ms.<pass> metrics, as ms/frame is the median
    of the totals: frame 0's BVH build is left out of both)."""
    w = ctx.wide[(ctx.wide.status == "ok") & (ctx.wide.params == DEFAULT_PARAMS)]
    passes = sorted(c[3:] for c in w.columns if c.startswith("ms.") and w[c].notna().any())
    if w.empty or not passes:
        return {"passes": [], "bars": []}
    mean = w.groupby(["backend", "method"])[[f"ms.{p}" for p in passes]].mean()
    colours = {p: PASS_COLOURS[i % len(PASS_COLOURS)] for i, p in enumerate(passes)}
    totals = mean.sum(axis=1, skipna=True)
    longest = float(totals.max()) or 1.0
    bars = []
    for (backend, method), row in mean.iterrows():
        parts = [
            {
                "pass": p,
                "ms": float(row[f"ms.{p}"]),
                "colour": colours[p],
                "width": 100.0 * float(row[f"ms.{p}"]) / longest,
            }
            for p in passes
            if np.isfinite(row[f"ms.{p}"])
        ]
        bars.append({"backend": backend, "method": method, "total": float(totals[(backend, method)]), "parts": parts})
    return {"passes": [{"name": p, "colour": colours[p]} for p in passes], "bars": bars}
