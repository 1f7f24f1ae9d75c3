"""Trends: each headline metric across the runs in the store, as small multiples: per metric one
figure with one small axes per scene (the y axis shared within the metric, so heights compare
across scenes) and in each one line per backend/method, one legend for the figure."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

from ..context import DEFAULT_PARAMS  # noqa: E402
from ..figures import save_svg  # noqa: E402

METRICS = [("rmspe", "RMSPE"), ("flip", "FLIP"), ("ms_frame", "ms/frame")]


def regressions(ctx) -> list[dict]:
    """What `visreuse nightly` found for this run (none for a plain `visreuse run`)."""
    df = ctx.store.regressions(ctx.run_id)
    return [{"kind": r.kind, "message": r.message, "baseline": r.baseline_run_id} for r in df.itertuples()]


def run_chain(ctx, limit: int = 30) -> list[dict]:
    """This run and the runs before it, newest first, each linked to its report and to its
    predecessor (the run `visreuse nightly` compares it with: the latest earlier finished run of
    the same spec). Reports are sibling folders (OUT/reports/run-N/)."""
    from pipeline.batch.nightly import baseline_run

    runs = ctx.store.runs()
    runs = runs[runs.id <= ctx.run_id].sort_values("id", ascending=False).head(limit)
    counts = ctx.store.frame("SELECT run_id, COUNT(*) AS n FROM regressions GROUP BY run_id")
    found = dict(zip(counts.run_id, counts.n))
    chain = []
    for r in runs.itertuples():
        before = baseline_run(ctx.store, int(r.id))
        chain.append(
            {
                "id": int(r.id),
                "url": f"../run-{int(r.id)}/index.html",
                "started": r.started,
                "git": (r.git_revision or "")[:12],
                "current": int(r.id) == ctx.run_id,
                "regressions": int(found.get(r.id, 0)),
                "previous": before,
                "previous_url": f"../run-{before}/index.html" if before else None,
            }
        )
    return chain


def small_multiples(h, label: str, path) -> int:
    """One axes per scene of the history rows `h` of one metric; -> the number of axes drawn."""
    scenes = sorted(h.scene.unique())
    cols = min(4, len(scenes))
    rows = -(-len(scenes) // cols)
    fig, axes = plt.subplots(
        rows, cols, figsize=(2.6 * cols, 1.9 * rows + 0.6), sharey=True, sharex=True, squeeze=False
    )
    series = sorted({(b, m) for b, m in zip(h.backend, h.method)})
    palette = plt.cm.tab10 if len(series) <= 10 else plt.cm.tab20
    colours = {s: palette(i % palette.N) for i, s in enumerate(series)}
    for ax, scene in zip(axes.flat, scenes):
        for (backend, method), g in h[h.scene == scene].groupby(["backend", "method"]):
            g = g.sort_values("run_id")
            ax.plot(g.run_id, g.value, marker=".", lw=1, color=colours[(backend, method)])
        ax.set_title(scene, fontsize=8)
        ax.grid(alpha=0.3)
        ax.tick_params(labelsize=7)
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    for ax in axes.flat[len(scenes) :]:
        ax.set_visible(False)
    for ax in axes[:, 0]:
        ax.set_ylabel(label, fontsize=8)
    for ax in axes[-1, :]:
        ax.set_xlabel("run", fontsize=8)
    handles = [plt.Line2D([], [], color=colours[s], marker=".", lw=1) for s in series]
    fig.legend(
        handles,
        [f"{b}/{m}" for b, m in series],
        loc="lower center",
        ncol=min(4, len(series)),
        fontsize=7,
        bbox_to_anchor=(0.5, 1.0),
        frameon=False,
    )
    fig.tight_layout()
    save_svg(fig, path)
    return int(np.count_nonzero([ax.get_visible() for ax in axes.flat]))


def build(ctx) -> dict:
    found = regressions(ctx)
    chain = run_chain(ctx)
    hist = ctx.store.history([m for m, _ in METRICS])
    # the reference is no method: it has no error, and its time would flatten every panel's y
    hist = hist[(hist.params == DEFAULT_PARAMS) & (hist.run_id <= ctx.run_id) & (hist.method != "reference")]
    runs = sorted(hist.run_id.unique())
    plots: list[dict] = []
    if len(runs) < 2:
        return {"runs": len(runs), "plots": plots, "regressions": found, "chain": chain}
    for metric, label in METRICS:
        h = hist[hist.name == metric]
        if h.empty:
            continue
        path, url = ctx.path("plots", f"trend_{metric}.svg")
        panels = small_multiples(h, label, path)
        plots.append({"title": label, "url": url, "panels": panels})
    return {"runs": len(runs), "plots": plots, "regressions": found, "chain": chain}
