"""Findings beyond the talk (issue 14 item 5), shown in the overview: what this project measured
that the talk (Tokuyoshi 2024) does not claim. Each states where it was measured (a bench script and
docs/methods.md); where this run holds the same comparison, its own numbers stand beside it.

The MIS question: docs/spec.md claims tokuyoshi2024 unbiased in luminance; its algebra is so
only under constant MIS weights, and on small images (RTXDI's 32 px radius a third of a 96x54
image) the default balance heuristic darkens colour_leak by ~1%. At the 1080p-equivalent radius
(the default, scaled with the width) bench/mis_question.py finds no bias under any MIS mode or
schedule, to within what its seeds detect: the run's own figure is tokuyoshi2024's luminance
over restir's on colour_leak, seed by seed (Embree, default parameters).
"""

from __future__ import annotations

from pipeline.analysis.significance import one_sample
from reports.context import DEFAULT_PARAMS

SCENE, METHOD, BASELINE, BACKEND = "colour_leak", "tokuyoshi2024", "restir", "embree"
MIS_QUESTION = (
    "tokuyoshi2024's luminance bias is a small-image effect: at the 1080p-equivalent spatial radius "
    "none is resolvable under any MIS mode (balance, pairwise, 1/M) or schedule (spatial, fraction, "
    "age): bench/mis_question.py, colour_leak (and petit_coin) at 320x180, 32 seeds, every interval holds 0 and "
    '±0.05-0.13% would have been detected with 80% power (docs/methods.md "The MIS question"). '
    "The default MIS mode (balance) stays: 1/M's RMSPE is no lower. The `fraction` schedule (a quarter "
    "of the spatial rays) gives tokuyoshi2024 a lower RMSPE with fewer rays and no resolvable bias "
    "(colour_leak 37.6% against 51.2%, petit_coin 52.9% against 60.3%)."
)


def _luminance_over_baseline(wide):
    """tokuyoshi2024's whole-image luminance over restir's, seed by seed (one reference: it cancels)."""
    w = wide[
        (wide.status == "ok") & (wide.scene == SCENE) & (wide.backend == BACKEND) & (wide.params == DEFAULT_PARAMS)
    ]
    if "rel_mean_error" not in w:
        return None
    of = lambda m: dict(zip(w[w.method == m].seed, w[w.method == m].rel_mean_error))  # noqa: E731
    ours, base = of(METHOD), of(BASELINE)
    pairs = {s: (1 + ours[s]) / (1 + base[s]) - 1 for s in sorted(set(ours) & set(base))}
    return one_sample(pairs) if pairs else None


def build(ctx) -> dict:
    d = _luminance_over_baseline(ctx.wide) if ctx.wide is not None and not ctx.wide.empty else None
    run = None
    if d is not None:
        run = (
            f"This run ({SCENE}, {BACKEND}, defaults): {METHOD}'s luminance over {BASELINE}'s "
            f"{d.describe(suffix='%')}" + (f", detectable at 80% power ±{100 * d.mde():.2f}%." if d.seeds >= 2 else ".")
        )
    return {"entries": [{"title": "The MIS question", "text": MIS_QUESTION, "run": run}]}
