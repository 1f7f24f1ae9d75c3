"""Plots (matplotlib SVG): accuracy vs time and vs rays with the Pareto front, bias/variance
bars, temporal delay per lag for animated scenes."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from pipeline.analysis import pareto  # noqa: E402

from .overview import params_label, summary_rows  # noqa: E402


def _save(ctx, fig, name: str) -> str:
    path, url = ctx.path("plots", name)
    fig.savefig(path, format="svg", bbox_inches="tight")
    plt.close(fig)
    return url


def _scatter(ctx, rows, xcol: str, xlabel: str, tag: str) -> str | None:
    pts = (
        rows[np.isfinite(rows.get(xcol, np.nan)) & np.isfinite(rows.get("rmspe", np.nan))]
        if xcol in rows and "rmspe" in rows
        else rows.iloc[0:0]
    )
    if pts.empty:
        return None
    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    for method, g in pts.groupby("method"):
        ax.scatter(g[xcol], 100 * g["rmspe"], label=method, s=28)
        for r in g.itertuples():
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
    return _save(ctx, fig, f"{tag}_{xcol}.svg")


def _bias_variance(ctx, rows, tag: str) -> str | None:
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
    ax.set_ylabel("relative MSE")
    ax.tick_params(axis="x", labelrotation=30, labelsize=7)
    ax.legend(fontsize=7)
    return _save(ctx, fig, f"{tag}_biasvar.svg")


def _temporal(ctx, scene: str, backend: str, tag: str) -> str | None:
    w = ctx.wide[(ctx.wide.scene == scene) & (ctx.wide.backend == backend) & (ctx.wide.status == "ok")]
    cost_cols = sorted([c for c in w.columns if c.startswith("temporal_delay.cost")], key=lambda c: int(c[19:]))
    if not cost_cols or w[cost_cols].isna().all().all():
        return None
    fig, ax = plt.subplots(figsize=(5.5, 3.2))
    for method, g in w.groupby("method"):
        cost = g[cost_cols].mean().to_numpy(float)
        if np.isfinite(cost).any():
            ax.plot(range(len(cost)), cost, marker="o", label=f"{method} (delay {int(np.nanargmin(cost))})")
    ax.set_xlabel("lag (frames)")
    ax.set_ylabel("shadow mismatch (fraction of pixels)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return _save(ctx, fig, f"{tag}_delay.svg")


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
        out.append({"scene": scene, "backend": backend, "plots": [{"title": t, "url": u} for t, u in plots if u]})
    return {"plots": out}
