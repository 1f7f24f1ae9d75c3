"""Trends: each headline metric across the runs in the store (one line per scene/backend/method)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ..context import DEFAULT_PARAMS  # noqa: E402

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


def build(ctx) -> dict:
    found = regressions(ctx)
    chain = run_chain(ctx)
    hist = ctx.store.history([m for m, _ in METRICS])
    hist = hist[(hist.params == DEFAULT_PARAMS) & (hist.run_id <= ctx.run_id)]
    runs = sorted(hist.run_id.unique())
    plots: list[dict] = []
    if len(runs) < 2:
        return {"runs": len(runs), "plots": plots, "regressions": found, "chain": chain}
    for metric, label in METRICS:
        h = hist[hist.name == metric]
        if h.empty:
            continue
        fig, ax = plt.subplots(figsize=(6, 3.2))
        for (scene, backend, method), g in h.groupby(["scene", "backend", "method"]):
            ax.plot(g.run_id, g.value, marker=".", label=f"{scene}/{backend}/{method}")
        ax.set_xlabel("run")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=5, ncol=2)
        path, url = ctx.path("plots", f"trend_{metric}.svg")
        fig.savefig(path, format="svg", bbox_inches="tight")
        plt.close(fig)
        plots.append({"title": label, "url": url})
    return {"runs": len(runs), "plots": plots, "regressions": found, "chain": chain}
