"""Plots (matplotlib SVG): accuracy vs time and vs rays with the Pareto front, bias/variance
bars, temporal delay per lag for animated scenes."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from pipeline.analysis import pareto  # noqa: E402

from ..context import DEFAULT_PARAMS  # noqa: E402
from ..figures import save_svg  # noqa: E402
from . import seed_intervals  # noqa: E402
from .overview import params_label, summary_rows  # noqa: E402


def _save(ctx, fig, name: str) -> str:
    path, url = ctx.path("plots", name)
    save_svg(fig, path)
    return url


def draw_accuracy(ax, pts, xcol: str, metric: str, scale: float, **style) -> list:
    """One marker per row of `pts` per method, with its seed interval as a y error bar (none
    for a point with one seed). -> the errorbar containers drawn (their bar lines carry the SVG
    id `seed-ci-<method>`)."""
    drawn = []
    for method, g in pts.groupby("method"):
        yerr = seed_intervals.errors(g, metric, scale)
        x, y = g[xcol].to_numpy(float), scale * g[metric].to_numpy(float)
        c = ax.errorbar(x, y, yerr=yerr, fmt="o", ms=4, capsize=3, lw=0.9, label=method, **style)
        if yerr is not None:
            for bars in c.lines[2]:
                bars.set_gid(f"seed-ci-{method}")
        drawn.append(c)
    return drawn


def _scatter(ctx, rows, xcol: str, xlabel: str, tag: str) -> tuple[str, str] | None:
    pts = (
        rows[np.isfinite(rows.get(xcol, np.nan)) & np.isfinite(rows.get("rmspe", np.nan))]
        if xcol in rows and "rmspe" in rows
        else rows.iloc[0:0]
    )
    if pts.empty:
        return None
    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    draw_accuracy(ax, pts, xcol, "rmspe", 100.0)
    for r in pts.itertuples():
        if params_label(r.params) != "defaults":
            ax.annotate(
                params_label(r.params).replace("spatial_fraction", "f"),
                (getattr(r, xcol), 100 * r.rmspe),
                fontsize=6,
                alpha=0.7,
            )
    front = pareto.pareto_front(pts, xcol, "rmspe")  # over all methods of the scene/backend
    ax.plot(front[xcol], 100 * front["rmspe"], "k--", lw=1, label="Pareto front")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("RMSPE (%)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return _save(ctx, fig, f"{tag}_{xcol}.svg"), seed_intervals.caption(pts, "rmspe")


def _bias_variance(ctx, rows, tag: str) -> tuple[str, str] | None:
    if "bv.bias" not in rows or "bv.variance" not in rows:
        return None
    g = rows[np.isfinite(rows["bv.bias"])]
    g = g[g.params == g.params.mode().iloc[0]] if len(g) else g
    if g.empty:
        return None
    fig, ax = plt.subplots(figsize=(5.5, 3.2))
    labels = list(g.method)
    ax.bar(labels, g["bv.bias"] ** 2, label="bias²")
    ax.bar(labels, g["bv.variance"], bottom=g["bv.bias"] ** 2, label="variance")
    # The split is one estimate from all seeds together: no per-seed value to put an interval
    # on. What the samples (seeds, or a static scene's frames) do say: the bias² estimate
    # includes variance / samples from their noise alone.
    note = "one estimate from all seeds together: no seed interval"
    if "bv.samples" in g and (g["bv.samples"] > 1).any():
        floor = (g["bv.variance"] / g["bv.samples"]).to_numpy(float)
        ax.scatter(labels, floor, marker="_", s=400, color="k", zorder=3, label="variance / samples")
        note += "; the tick is variance / samples, the bias² their noise alone gives"
    ax.set_ylabel("relative MSE")
    ax.tick_params(axis="x", labelrotation=30, labelsize=7)
    ax.legend(fontsize=7)
    return _save(ctx, fig, f"{tag}_biasvar.svg"), note


def _temporal(ctx, scene: str, backend: str, tag: str) -> tuple[str, str] | None:
    w = ctx.wide[
        (ctx.wide.scene == scene)
        & (ctx.wide.backend == backend)
        & (ctx.wide.status == "ok")
        & (ctx.wide.params == DEFAULT_PARAMS)
    ]
    cost_cols = sorted([c for c in w.columns if c.startswith("temporal_delay.cost")], key=lambda c: int(c[19:]))
    if not cost_cols or w[cost_cols].isna().all().all():
        return None
    fig, ax = plt.subplots(figsize=(5.5, 3.2))
    seeds, with_bar = [], []
    for method, g in w.groupby("method"):
        stats = [seed_intervals.interval(g[c]) for c in cost_cols]
        cost = np.array([m for m, _ in stats])
        half = np.array([h for _, h in stats])
        if np.isfinite(cost).any():
            seeds.append(int(np.isfinite(g[cost_cols].to_numpy(float)).any(axis=1).sum()))
            with_bar.append(bool(np.isfinite(half).any()))
            c = ax.errorbar(
                range(len(cost)),
                cost,
                yerr=half if np.isfinite(half).any() else None,
                marker="o",
                ms=4,
                capsize=3,
                label=f"{method} (delay {int(np.nanargmin(cost))})",
            )
            for bars in c.lines[2]:
                bars.set_gid(f"seed-ci-{method}")
    ax.set_xlabel("lag (frames)")
    ax.set_ylabel("shadow mismatch (fraction of pixels)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return _save(ctx, fig, f"{tag}_delay.svg"), seed_intervals.note(seeds, with_bar)


def build(ctx) -> dict:
    rows = summary_rows(ctx)
    out: list[dict] = []
    if rows.empty:
        return {"plots": out}
    for (scene, backend), g in rows.groupby(["scene", "backend"]):
        g = g[g.method != "reference"]
        tag = f"{scene}_{backend}".replace("/", "_")
        plots = [
            ("accuracy vs time", _scatter(ctx, g, "ms_frame", "ms per frame (median, steady frames)", tag)),
            ("accuracy vs rays", _scatter(ctx, g, "rays_per_pixel", "measured rays / pixel", tag)),
            ("bias / variance (relative MSE split)", _bias_variance(ctx, g, tag)),
            ("temporal delay", _temporal(ctx, scene, backend, tag)),
        ]
        out.append(
            {
                "scene": scene,
                "backend": backend,
                "plots": [{"title": t, "url": p[0], "note": p[1]} for t, p in plots if p],
            }
        )
    return {"plots": out}
