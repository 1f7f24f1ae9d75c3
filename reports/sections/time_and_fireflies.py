"""Time comparisons the batch can stand behind, warm-up, and fireflies: per backend and scene
each method's time per frame over restir's, seed by seed from the jobs rendered back to back
(pipeline/analysis/time_ratios.py); what each backend pays once a process before its timed
frames (render.json `warmup`, the store's `warmup_ms`); and the jobs whose RMSPE the top 0.01%
of pixels rule (pipeline/metrics/fireflies.py), which the overview's table flags beside the
RMSPE (`flag`). Default parameters only."""

from __future__ import annotations

import numpy as np

from pipeline.analysis import time_ratios
from pipeline.analysis.timing import median_interval
from pipeline.metrics.fireflies import FLAG, TOP_SHARE, ruled_by_fireflies

from ..context import DEFAULT_PARAMS

MARK = "⚑"  # beside an RMSPE the fireflies rule


def flag(row: dict) -> str:
    """' ⚑' after a summary row's RMSPE where the mean firefly share over its seeds is >= FLAG."""
    share = row.get("firefly_share")
    return f" {MARK}" if share is not None and ruled_by_fireflies(float(share)) else ""


def with_firefly_flags(matrix: dict, rows) -> dict:
    """An RMSPE matrix (overview_matrix) whose cells carry the flag where the mean firefly share
    of that scene and method over its seeds reaches FLAG. rows: the matrix's backend's jobs."""
    if "firefly_share" not in rows:
        return matrix
    shares = rows.groupby(["scene", "method"]).firefly_share.mean()
    for row in matrix["rows"]:
        for cell in row["cells"]:
            share = shares.get((row["scene"], cell["method"]))
            if share is not None and ruled_by_fireflies(float(share)):
                cell["text"] += f" {MARK}"
                cell["title"] += (
                    f"; {100 * share:.0f}% of its squared error in the top {100 * TOP_SHARE:.2g}% of pixels"
                )
    return matrix


def with_time_ratios(matrix: dict, rows) -> dict:
    """An ms/frame matrix (overview_matrix) whose cells' hover text adds the method's time over
    restir's on the row's scene, seed by seed from the adjacent jobs: a winner by the mean ms
    alone hides whether the seeds' pairs agree. rows: the matrix's backend's jobs."""
    for row in matrix["rows"]:
        scene = rows[rows.scene == row["scene"]]
        for cell in row["cells"]:
            if cell["method"] == time_ratios.BASELINE or not len(scene):
                continue
            iv = time_ratios.time_ratio(scene, cell["method"], time_ratios.BASELINE)
            if iv.n:
                cell["title"] += f"; time / {time_ratios.BASELINE}'s, seed by seed: {time_ratios.text(iv)}"
    return matrix


def _ratios(w) -> list[dict]:
    return [
        {
            "backend": r["backend"],
            "scene": r["scene"],
            "method": r["method"],
            "baseline": r["baseline"],
            "ratio": time_ratios.text(r["ratio"]),
            "seeds": r["ratio"].n,
        }
        for r in time_ratios.ratio_table(w, DEFAULT_PARAMS)
    ]


def _warmups(w) -> list[dict]:
    """Per backend and method: the jobs that paid a warm-up, its median ms [interval], and the
    most kernels any timed frame of them built (Mitsuba: 0 where the warm-up covered them)."""
    if "warmup_ms" not in w:
        return []
    out = []
    for (backend, method), g in w.groupby(["backend", "method"], sort=True):
        paid = g.warmup_ms[g.warmup_ms > 0].to_numpy(float)
        kernels = g["kernels_compiled_in_frames"] if "kernels_compiled_in_frames" in g else None
        built = kernels.max() if kernels is not None and kernels.notna().any() else np.nan
        if not len(paid) and not np.isfinite(built):
            continue
        out.append(
            {
                "backend": backend,
                "method": method,
                "jobs": f"{len(paid)} of {len(g)}",
                "ms": median_interval(paid).text(".0f") if len(paid) else "–",
                "kernels": "–" if not np.isfinite(built) else f"{built:.0f}",
            }
        )
    return out


def _fireflies(w) -> list[dict]:
    """The (scene, backend, method) groups whose mean firefly share reaches FLAG."""
    if "firefly_share" not in w:
        return []
    cols = [c for c in ("rmspe", "rmspe.trimmed", "firefly_share") if c in w]
    means = w.groupby(["scene", "backend", "method"], sort=True)[cols].mean()
    out = []
    for (scene, backend, method), r in means.iterrows():
        if ruled_by_fireflies(r["firefly_share"]):
            out.append(
                {
                    "scene": scene,
                    "backend": backend,
                    "method": method,
                    "share": f"{100 * r['firefly_share']:.1f}%",
                    "rmspe": f"{100 * r['rmspe']:.1f}%",
                    "trimmed": f"{100 * r.get('rmspe.trimmed', np.nan):.1f}%",
                }
            )
    return out


def build(ctx) -> dict:
    w = ctx.wide
    if w.empty or "params" not in w:
        return {}
    w = w[(w.status == "ok") & (w.params == DEFAULT_PARAMS) & (w.method != "reference")]
    return {
        "ratios": _ratios(w),
        "baseline": time_ratios.BASELINE,
        "warmups": _warmups(w),
        "fireflies": _fireflies(w),
        "top": f"{100 * TOP_SHARE:.2g}%",
        "flag": f"{100 * FLAG:.0f}%",
        "mark": MARK,
    }
