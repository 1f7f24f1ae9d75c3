"""Overview: scene x method x backend table (RMSPE, bias, FLIP, ms, rays/pixel) and verdicts."""
from __future__ import annotations

import json

import numpy as np
import pandas as pd

from pipeline.analysis.significance import one_sample, paired_difference

from ..context import DEFAULT_PARAMS

COLUMNS = [("rmspe", "RMSPE", "pct"), ("bv.bias", "bias (seeds)", "pct"), ("rel_mean_error", "mean error", "pct"),
           ("flip", "FLIP", "f3"), ("leak", "colour leak", "pct"), ("bv.colour_bias", "colour bias (seeds)", "pct"),
           ("temporal_delay.subframe", "delay (frames)", "f2"),
           ("ms_frame", "ms/frame", "f2"), ("rays_per_pixel", "rays/pixel", "f2"), ("xref.rmspe", "vs embree", "pct")]

# (better, than, metric, what it means): verdicts of METHODS.md's "facts worth a test" and of
# the seed's claim. Not "tokuyoshi2024 below restir": in a static scene restir equals wyman2021
# (tested below), and in an animated one restir's fresh final ray has no temporal delay, so
# neither ordering is a claim of the spec.
COMPARISONS = [("tokuyoshi2024", "wyman2021", "rmspe", "in RMSPE at equal rays"),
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


def per_seed(ctx) -> pd.DataFrame:
    """One row per ok job (one seed), with abs_leak and the scene's `animated` flag (None where
    the store does not say) added: what the verdicts test."""
    w = ctx.wide[ctx.wide.status == "ok"].copy()
    if "leak" in w:
        w["abs_leak"] = w["leak"].abs()
    scenes = ctx.scenes if ctx.scenes is not None else pd.DataFrame()
    animated = dict(zip(scenes.name, scenes.animated)) if not scenes.empty else {}
    w["animated"] = [bool(animated[n]) if n in animated and animated[n] is not None else None for n in w.scene]
    return w


def _by_seed(g: pd.DataFrame, method: str, metric: str) -> dict:
    rows = g[g.method == method]
    return {int(s): float(v) for s, v in zip(rows.seed, pd.to_numeric(rows[metric], errors="coerce"))}


def verdicts(seeds: pd.DataFrame) -> list[dict]:
    """METHODS.md's expected orderings, each tested on per-seed scores (pipeline.analysis.
    significance): ok True where the expected direction is significant, False where the opposite
    is, None where the seeds cannot tell (inconclusive, or a single seed: untested)."""
    out = []
    if seeds.empty:
        return out
    for (scene, backend, params), g in seeds.groupby(["scene", "backend", "params"]):
        methods = set(g.method)
        label = params_label(params)
        for better, than, metric, what in COMPARISONS:
            if better not in methods or than not in methods or metric not in g:
                continue
            d = paired_difference(_by_seed(g, better, metric), _by_seed(g, than, metric))
            if d is None:
                continue
            a, b = (float(np.nanmean(list(_by_seed(g, m, metric).values()))) for m in (better, than))
            state = d.state()
            word = {"lower": "below", "higher": "NOT below", "untested": "below" if d.mean < 0 else "NOT below",
                    "inconclusive": "not distinguishable from"}[state]
            out.append({"scene": scene, "backend": backend, "claim": f"{better} below {than} {what}", "params": label, "ok": {"lower": True, "higher": False}.get(state),
                        "text": f"{better} {word} {than} {what} ({fmt(a, 'pct')} vs {fmt(b, 'pct')}: "
                                f"{d.describe()}; {label})"})
        static = "animated" in g and (g.animated == False).all()  # noqa: E712 (None: unknown)
        if static and {"wyman2021", "restir"} <= methods and json.loads(params) == json.loads(DEFAULT_PARAMS):
            # METHODS.md: in a static scene under the default schedule, the same image per seed.
            a, b = _by_seed(g, "wyman2021", "rmspe"), _by_seed(g, "restir", "rmspe")
            shared = sorted(set(a) & set(b))
            differ = [s for s in shared if not a[s] == b[s]]
            if shared:
                out.append({"scene": scene, "backend": backend, "claim": "wyman2021 equals restir (static scene)", "params": label, "ok": not differ,
                            "text": f"wyman2021 {'equals' if not differ else 'does NOT equal'} restir in a static "
                                    f"scene (RMSPE {'equal on all' if not differ else f'different on {len(differ)} of'} "
                                    f"{len(shared)} seeds; {label})"})
        if static and "tokuyoshi2024" in methods and "rel_mean_error" in g:
            # METHODS.md: unbiased in luminance (a static scene: no temporal delay). Not rejecting
            # is what can be shown; the interval says how small a bias the seeds would have seen.
            d = one_sample(_by_seed(g, "tokuyoshi2024", "rel_mean_error"))
            if d is not None:
                state = d.state()
                ok = None if state == "untested" else state == "inconclusive"
                word = {"inconclusive": "shows no luminance bias", "untested": "luminance bias untested"}.get(
                    state, "is biased in luminance")
                out.append({"scene": scene, "backend": backend, "claim": "tokuyoshi2024 shows no luminance bias (static scene)", "params": label, "ok": ok,
                            "text": f"tokuyoshi2024 {word} (mean error {d.describe(suffix='%')}; {label})"})
        if {"tokuyoshi2024", "tokuyoshi2024-rgb"} <= methods and "rel_mean_error" in g:
            # METHODS.md: -rgb keeps tokuyoshi2024's luminance, seed for seed.
            a, b = _by_seed(g, "tokuyoshi2024-rgb", "rel_mean_error"), _by_seed(g, "tokuyoshi2024", "rel_mean_error")
            shared = [s for s in sorted(set(a) & set(b)) if np.isfinite(a[s]) and np.isfinite(b[s])]
            if shared:
                worst = max(abs(a[s] - b[s]) for s in shared)
                ok = worst <= 1e-4
                out.append({"scene": scene, "backend": backend, "claim": "tokuyoshi2024-rgb keeps the luminance of tokuyoshi2024", "params": label, "ok": ok,
                            "text": f"tokuyoshi2024-rgb {'keeps' if ok else 'does NOT keep'} the luminance of "
                                    f"tokuyoshi2024 (mean error equal to {worst:.1e} on {len(shared)} seeds; {label})"})
        if "bitterli2020" in methods and "rel_mean_error" in g:
            d = one_sample(_by_seed(g, "bitterli2020", "rel_mean_error"))
            if d is None:
                continue
            state = d.state()
            word = {"lower": "darkens", "higher": "does NOT darken", "untested": "darkens" if d.mean < 0 else
                    "does NOT darken", "inconclusive": "darkening not distinguishable from noise"}[state]
            out.append({"scene": scene, "backend": backend, "claim": "bitterli2020 darkens", "params": label, "ok": {"lower": True, "higher": False}.get(state),
                        "text": f"bitterli2020 {word} (mean error {d.describe(suffix='%')}; {label})"})
    return out


MARK = {True: "✓", False: "✗", None: "?"}


def verdict_matrix(items: list[dict]) -> dict:
    """The verdicts as a table: a row per (claim, parameters), a column per scene, in each cell
    every backend's mark (✓ holds, ✗ the opposite holds, ? cannot tell) with its full text as
    the tooltip; rows with a ✗ first, then those with a ?."""
    scenes = sorted({v["scene"] for v in items})
    rows: dict[tuple, dict] = {}
    for v in items:
        row = rows.setdefault((v["claim"], v["params"]), {"claim": v["claim"], "params": v["params"],
                                                          "cells": {s: [] for s in scenes}})
        row["cells"][v["scene"]].append({"backend": v["backend"], "short": v["backend"][:1], "mark": MARK[v["ok"]],
                                         "text": v["text"],
                                         "cls": {True: "ok", False: "bad", None: "unsure"}[v["ok"]]})
    order = lambda r: (-sum(c["mark"] == "✗" for cs in r["cells"].values() for c in cs),  # noqa: E731
                       -sum(c["mark"] == "?" for cs in r["cells"].values() for c in cs), r["claim"], r["params"])
    table = sorted(rows.values(), key=order)
    for r in table:
        r["cells"] = [r["cells"][s] for s in scenes]
    counts = {m: sum(MARK[v["ok"]] == m for v in items) for m in MARK.values()}
    backends = sorted({v["backend"] for v in items})
    return {"scenes": scenes, "rows": table, "counts": counts,
            "legend": ", ".join(f"{b[:1]} {b}" for b in backends)}


def build(ctx) -> dict:
    rows = summary_rows(ctx)
    table = []
    for r in rows.to_dict("records") if not rows.empty else []:
        table.append({"scene": r["scene"], "backend": r["backend"], "method": r["method"],
                      "params": params_label(r["params"]),
                      "cells": [fmt(r.get(c), kind) for c, _, kind in COLUMNS]})
    counts = ctx.jobs.status.value_counts().to_dict()
    not_ok = ctx.jobs[ctx.jobs.status != "ok"][["scene", "backend", "method", "seed", "status", "reason"]]
    found = verdicts(per_seed(ctx))
    return {"headers": [h for _, h, _ in COLUMNS], "rows": table, "verdicts": found,
            "verdict_matrix": verdict_matrix(found),
            "counts": counts, "not_ok": not_ok.to_dict("records"), "problems": ctx.store.problems(ctx.run_id)}
