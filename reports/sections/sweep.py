"""Sweep: what accuracy costs. Per scene/backend/resolution where a method ran more than one
setting: RMSPE and FLIP against ms/frame and measured rays/pixel with the Pareto front over all
methods, the cheapest setting reaching each target error, and equal-time / equal-error
comparisons against tokuyoshi2024 at its defaults. The numbers come from
pipeline.analysis.pareto; this module only draws and formats them. Where the sweep ran
interleaved timing repeats (`with_intervals`), ms/frame is the median over every steady frame of
every repeat and seed, drawn with its 95% interval as an error bar and marked noisy in the tables
when that interval is wider than 10% of it (pipeline.analysis.timing). Each point's error (y)
carries its seed interval (seed_intervals)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from pipeline.analysis import pareto  # noqa: E402
from pipeline.analysis.timing import median_interval  # noqa: E402

from ..context import DEFAULT_PARAMS  # noqa: E402
from ..figures import save_svg  # noqa: E402
from . import seed_intervals  # noqa: E402
from .overview import fmt, params_label, summary_rows  # noqa: E402

ANCHOR_METHOD = "tokuyoshi2024"
PLOTS = [("ms_frame", "rmspe"), ("rays_per_pixel", "rmspe"), ("ms_frame", "flip"), ("rays_per_pixel", "flip")]
LABELS = {
    "ms_frame": "ms per frame (median, steady frames)",
    "rays_per_pixel": "measured rays / pixel",
    "rmspe": "RMSPE (%)",
    "flip": "FLIP",
}


def run_rows(ctx) -> pd.DataFrame:
    """summary_rows of the run (mean over seeds) with its resolution as a column."""
    rows = summary_rows(ctx)
    if rows.empty:
        return rows
    res = (ctx.run.get("spec") or {}).get("resolution")
    rows = rows[rows.method != "reference"].copy()
    rows["resolution"] = f"{res[0]}x{res[1]}" if res else "scene"
    for c in ("rmspe", "flip", "ms_frame", "rays_per_pixel"):
        if c not in rows:
            rows[c] = np.nan
    return rows


def with_intervals(rows: pd.DataFrame, timings: pd.DataFrame, jobs: pd.DataFrame) -> pd.DataFrame:
    """rows with ms_frame replaced by the median of every steady frame's total ms of the same
    setting in `timings` (the store's timings of every repeat's run; `jobs` their jobs), and
    ms_frame_lo / ms_frame_hi / ms_noisy / ms_samples from its 95% interval."""
    if rows.empty or timings.empty:
        return rows
    t = timings[timings["pass"] == "total"].merge(
        jobs.rename(columns={"key": "job_key"})[
            ["job_key", "run_id", "scene", "backend", "method", "params", "frames"]
        ],
        on=["job_key", "run_id"],
    )
    t = t[(t.frame >= 1) | (t.frames <= 1)]  # frame 0 pays the first touches
    stats = {}
    for key, g in t.groupby(["scene", "backend", "method", "params"]):
        stats[key] = median_interval(g.ms)
    rows = rows.copy()
    ivs = [stats.get((r.scene, r.backend, r.method, r.params)) for r in rows.itertuples()]
    rows["ms_frame"] = [iv.median if iv else ms for iv, ms in zip(ivs, rows.ms_frame)]
    rows["ms_frame_lo"] = [iv.lo if iv else np.nan for iv in ivs]
    rows["ms_frame_hi"] = [iv.hi if iv else np.nan for iv in ivs]
    rows["ms_noisy"] = [bool(iv.noisy) if iv else True for iv in ivs]
    rows["ms_samples"] = [iv.n if iv else 0 for iv in ivs]
    return rows


def _ms_text(rows: pd.DataFrame, method, params, ms) -> str:
    """ms/frame as the tables show it: the median, with its interval and `noisy` when known."""
    if method is None or "ms_frame_lo" not in rows:
        return fmt(ms, "f2")
    hit = rows[(rows.method == method) & (rows.params == params)]
    if hit.empty or not np.isfinite(hit.ms_frame_lo.iloc[0]):
        return fmt(ms, "f2")
    r = hit.iloc[0]
    return f"{fmt(ms, 'f2')} [{fmt(r.ms_frame_lo, 'f2')}–{fmt(r.ms_frame_hi, 'f2')}]" + (" noisy" if r.ms_noisy else "")


def has_sweep(rows: pd.DataFrame) -> bool:
    return not rows.empty and bool((rows.groupby("method").params.nunique() > 1).any())


def _plot(rows: pd.DataFrame, cost: str, error: str, path) -> str | None:
    """-> the caption's note on the error bars, None when nothing was drawn."""
    pts = pareto.finite_rows(rows, cost, error)
    if pts.empty:
        return None
    scale = 100.0 if error == "rmspe" else 1.0
    fig, ax = plt.subplots(figsize=(5.8, 3.8))
    bars = cost == "ms_frame" and "ms_frame_lo" in pts
    for method, g in pts.groupby("method"):
        # y: the seed interval of the error; x: the median's 95% interval over the repeats
        yerr = seed_intervals.errors(g, error, scale)
        xerr = (
            np.array(
                [
                    (g.ms_frame - g.ms_frame_lo).clip(lower=0).fillna(0).to_numpy(float),
                    (g.ms_frame_hi - g.ms_frame).clip(lower=0).fillna(0).to_numpy(float),
                ]
            )
            if bars
            else None
        )
        x, y = g[cost].to_numpy(float), scale * g[error].to_numpy(float)
        c = ax.errorbar(x, y, xerr=xerr, yerr=yerr, fmt="o", ms=4, capsize=2, lw=0.8, label=method)
        if yerr is not None:
            c.lines[2][-1].set_gid(f"seed-ci-{method}")  # the y bars come last
    front = pareto.pareto_front(pts, cost, error)
    ax.plot(front[cost], scale * front[error], "k--", lw=1)
    ax.scatter(
        front[cost], scale * front[error], s=70, facecolors="none", edgecolors="k", label="Pareto front (all methods)"
    )
    ax.set_xlabel(LABELS[cost] + (" with its 95% interval" if bars else ""))
    ax.set_ylabel(LABELS[error])
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6)
    save_svg(fig, path)
    return seed_intervals.caption(pts, error)


def _setting(method, params) -> str:
    return "–" if method is None else f"{method} ({params_label(params)})"


def analyse(rows: pd.DataFrame, write_plot) -> dict:
    """One scene/backend/resolution group -> the template's dict. write_plot(name) -> (path,
    url), or None for tables only."""
    plots = []
    for cost, error in PLOTS if write_plot else ():
        path, url = write_plot(f"{cost}_{error}.svg")
        note = _plot(rows, cost, error, path)
        if note is not None:
            plots.append({"title": f"{error.upper()} vs {cost}", "url": url, "note": note})
    targets = pareto.choose_targets(rows["rmspe"])
    by_ms = pareto.cheapest_for_targets(rows, targets, "ms_frame")
    by_rays = pareto.cheapest_for_targets(rows, targets, "rays_per_pixel")
    cheapest = [
        {
            "target": fmt(t, "pct"),
            "by_ms": _setting(a.method, a.params),
            "ms": _ms_text(rows, a.method, a.params, a.ms_frame),
            "rmspe_ms": fmt(a.rmspe, "pct"),
            "by_rays": _setting(b.method, b.params),
            "rays": fmt(b.rays_per_pixel, "f2"),
            "rmspe_rays": fmt(b.rmspe, "pct"),
        }
        for t, a, b in zip(targets, by_ms.itertuples(), by_rays.itertuples())
    ]
    front = pareto.pareto_front(rows, "ms_frame", "rmspe")
    out = {
        "plots": plots,
        "cheapest": cheapest,
        "settings": int(len(rows)),
        "front": [
            {
                "setting": _setting(r.method, r.params),
                "ms": _ms_text(rows, r.method, r.params, r.ms_frame),
                "rays": fmt(r.rays_per_pixel, "f2"),
                "rmspe": fmt(r.rmspe, "pct"),
            }
            for r in front.itertuples()
        ],
        "equal_time": [],
        "equal_error": [],
        "anchor": None,
    }
    anchor = pareto.anchor_row(rows, ANCHOR_METHOD, DEFAULT_PARAMS)
    if anchor is not None and np.isfinite(anchor.ms_frame) and np.isfinite(anchor.rmspe):
        out["anchor"] = (
            f"{ANCHOR_METHOD} at defaults: {fmt(anchor.ms_frame, 'f2')} ms, RMSPE {fmt(anchor.rmspe, 'pct')}"
        )
        out["equal_time"] = [
            {
                "method": r.method,
                "setting": params_label(r.params) if r.params else "–",
                "rmspe": fmt(r.rmspe, "pct"),
                "ms": _ms_text(rows, r.method, r.params, r.ms_frame),
                "ratio": fmt(r.error_ratio, "f2"),
            }
            for r in pareto.equal_time(rows, anchor).itertuples()
        ]
        out["equal_error"] = [
            {
                "method": r.method,
                "setting": params_label(r.params) if r.params else "–",
                "rmspe": fmt(r.rmspe, "pct"),
                "ms": _ms_text(rows, r.method, r.params, r.ms_frame),
                "ratio": fmt(r.cost_ratio, "f2"),
            }
            for r in pareto.equal_error(rows, anchor).itertuples()
        ]
    return out


def analyse_all(rows: pd.DataFrame, path_for) -> list[dict]:
    """Every scene/backend/resolution group that holds a sweep. path_for(name) -> (path, url),
    or None for tables only."""
    groups = []
    for (scene, backend, res), g in rows.groupby(["scene", "backend", "resolution"]):
        if not has_sweep(g):
            continue
        tag = f"sweep_{scene}_{backend}_{res}".replace("/", "_")
        groups.append(
            {
                "scene": scene,
                "backend": backend,
                "resolution": res,
                **analyse(
                    g.reset_index(drop=True), (lambda name, tag=tag: path_for(f"{tag}_{name}")) if path_for else None
                ),
            }
        )
    return groups


def build(ctx) -> dict:
    """In a run's report: the tables only. Its plots section already draws accuracy vs time and
    rays with the front for every scene/backend; drawing them again would only add SVGs to
    every default run (`visreuse sweep`'s own page draws them, with FLIP)."""
    rows = run_rows(ctx)
    if rows.empty:
        return {"groups": []}
    return {"groups": analyse_all(rows, None)}


def markdown(groups: list[dict]) -> str:
    """The tables of analyse_all's groups as markdown (for sweep.md and bench/README.md)."""

    def table(header, rows):
        return "\n".join(
            ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)] + ["| " + " | ".join(r) + " |" for r in rows]
        )

    parts = []
    for g in groups:
        parts.append(f"**{g['scene']} / {g['backend']} / {g['resolution']}** ({g['settings']} settings)")
        parts.append(
            table(
                ["target RMSPE", "cheapest by ms/frame", "ms", "RMSPE", "cheapest by rays/pixel", "rays/px", "RMSPE"],
                [
                    [r["target"], r["by_ms"], r["ms"], r["rmspe_ms"], r["by_rays"], r["rays"], r["rmspe_rays"]]
                    for r in g["cheapest"]
                ],
            )
        )
        if g["anchor"]:
            parts.append(f"Against {g['anchor']}:")
            et = {r["method"]: r for r in g["equal_time"]}
            parts.append(
                table(
                    [
                        "method",
                        "best RMSPE within ±10% time (setting)",
                        "RMSPE / anchor's",
                        "cheapest ms at RMSPE ≤ anchor's +10% (setting)",
                        "time / anchor's",
                    ],
                    [
                        [
                            r["method"],
                            f"{et[r['method']]['rmspe']} ({et[r['method']]['setting']})",
                            et[r["method"]]["ratio"],
                            f"{r['ms']} ({r['setting']})",
                            r["ratio"],
                        ]
                        for r in g["equal_error"]
                    ],
                )
            )
    return "\n\n".join(parts) + "\n"
