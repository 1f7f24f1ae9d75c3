"""The report's verdicts: METHODS.md's "facts worth a test" and the seed's claim, each checked on
a run's per-seed scores (significance.py) for every (scene, backend, parameters).

`verdicts` takes one row per ok job with the columns scene, backend, method, params (the JSON of
the full parameters), seed, animated (True / False / None: unknown) and the scores it tests
(rmspe, abs_leak, rel_mean_error); a claim whose methods or scores are missing is left out. Each
verdict is {scene, backend, claim, params (label), ok, text}: ok True where the claim holds
(significantly, or exactly for the equalities), False where the opposite holds, None where the
seeds cannot tell (inconclusive, or one seed: untested).
"""
from __future__ import annotations

import json
from collections.abc import Callable
from functools import partial

import numpy as np
import pandas as pd

from .significance import Difference, one_sample, paired_difference

# (better, than, metric, what it means). Not "tokuyoshi2024 below restir": in a static scene
# restir equals wyman2021 (a claim of its own below), and in an animated one restir's fresh final
# ray has no temporal delay, so neither ordering is a claim of the spec.
ORDERINGS = [("tokuyoshi2024", "wyman2021", "rmspe", "in RMSPE at equal rays"),
             ("tokuyoshi2024-rgb", "tokuyoshi2024", "abs_leak", "in colour leak"),
             ("tokuyoshi2024+bitterli2020", "tokuyoshi2024", "abs_leak", "in colour leak")]
SIGNIFICANT = {"lower": True, "higher": False}   # state -> ok, for "lower is the claim"
MARK = {True: "✓", False: "✗", None: "?"}


def pct(value: float) -> str:
    return f"{100 * value:.1f}%" if value is not None and np.isfinite(value) else "–"


def by_seed(g: pd.DataFrame, method: str, metric: str) -> dict[int, float]:
    rows = g[g.method == method]
    return {int(s): float(v) for s, v in zip(rows.seed, pd.to_numeric(rows[metric], errors="coerce"))}


def _ordering(g, better, than, metric, what) -> tuple[bool | None, str] | None:
    d = paired_difference(by_seed(g, better, metric), by_seed(g, than, metric))
    if d is None:
        return None
    a, b = (float(np.nanmean(list(by_seed(g, m, metric).values()))) for m in (better, than))
    state = d.state()
    word = {"lower": "below", "higher": "NOT below", "untested": "below" if d.mean < 0 else "NOT below",
            "inconclusive": "not distinguishable from"}[state]
    return SIGNIFICANT.get(state), f"{better} {word} {than} {what} ({pct(a)} vs {pct(b)}: {d.describe()}"


def _wyman_equals_restir(g) -> tuple[bool, str] | None:
    """In a static scene under the default schedule, the same image per seed (RMSPE equal)."""
    a, b = by_seed(g, "wyman2021", "rmspe"), by_seed(g, "restir", "rmspe")
    shared = sorted(set(a) & set(b))
    if not shared:
        return None
    differ = [s for s in shared if not a[s] == b[s]]
    if differ:
        return False, f"wyman2021 does NOT equal restir in a static scene (RMSPE different on {len(differ)} of {len(shared)} seeds"
    return True, f"wyman2021 equals restir in a static scene (RMSPE equal on all {len(shared)} seeds"


def _against_restir(g, method: str) -> tuple[Difference | None, str]:
    """method's mean luminance error less restir's, paired by seed: both are measured against the
    same reference, so the reference's own error (common to every seed, and at 1024 spp as large
    as a small bias) cancels; restir is unbiased (METHODS.md). Without restir: against 0, the
    reference's error included."""
    mine = by_seed(g, method, "rel_mean_error")
    if "restir" in set(g.method):
        base = by_seed(g, "restir", "rel_mean_error")
        a, b = (float(np.nanmean(list(x.values()))) for x in (mine, base))
        return paired_difference(mine, base), f"mean error {pct(a)} vs restir's {pct(b)}: "
    return one_sample(mine), "mean error against the reference: "


def _no_luminance_bias(g) -> tuple[bool | None, str] | None:
    """tokuyoshi2024 is unbiased in luminance (static: no temporal delay). Not rejecting is what
    can be shown; the interval says how small a bias the seeds would have seen."""
    d, what = _against_restir(g, "tokuyoshi2024")
    if d is None:
        return None
    state = d.state()
    ok = None if state == "untested" else state == "inconclusive"
    # Biased is a finding, not a bug: docs/methods.md shows the spec's claim needs constant MIS weights.
    word = {"inconclusive": "shows no luminance bias", "untested": "luminance bias untested"}.get(
        state, "is biased in luminance, as chained WIS visibility under varying MIS weights is, docs/methods.md")
    return ok, f"tokuyoshi2024 {word} ({what}{d.describe()}"


def _rgb_keeps_luminance(g) -> tuple[bool, str] | None:
    """tokuyoshi2024-rgb keeps tokuyoshi2024's luminance, seed for seed."""
    a, b = by_seed(g, "tokuyoshi2024-rgb", "rel_mean_error"), by_seed(g, "tokuyoshi2024", "rel_mean_error")
    shared = [s for s in sorted(set(a) & set(b)) if np.isfinite(a[s]) and np.isfinite(b[s])]
    if not shared:
        return None
    worst = max(abs(a[s] - b[s]) for s in shared)
    ok = worst <= 1e-4
    return ok, (f"tokuyoshi2024-rgb {'keeps' if ok else 'does NOT keep'} the luminance of tokuyoshi2024 "
                f"(mean error equal to {worst:.1e} on {len(shared)} seeds")


def _bitterli_darkens(g) -> tuple[bool | None, str] | None:
    d, what = _against_restir(g, "bitterli2020")
    if d is None:
        return None
    state = d.state()
    word = {"lower": "darkens", "higher": "does NOT darken", "untested": "darkens" if d.mean < 0 else "does NOT darken",
            "inconclusive": "darkening not distinguishable from noise"}[state]
    return SIGNIFICANT.get(state), f"bitterli2020 {word} ({what}{d.describe()}"


def verdicts(seeds: pd.DataFrame, default_params: str, label: Callable[[str], str]) -> list[dict]:
    """label: the parameters' JSON -> what the report calls them (e.g. 'defaults')."""
    out: list[dict] = []
    if seeds.empty:
        return out
    default = json.loads(default_params)
    for (scene, backend, params), g in seeds.groupby(["scene", "backend", "params"]):
        methods, name = set(g.method), label(params)
        static = "animated" in g and (g.animated == False).all()  # noqa: E712 (None: unknown)
        checks: list[tuple[str, Callable[[], tuple | None]]] = [
            (f"{better} below {than} {what}", partial(_ordering, g, better, than, metric, what))
            for better, than, metric, what in ORDERINGS if {better, than} <= methods and metric in g]
        if static and {"wyman2021", "restir"} <= methods and json.loads(params) == default:
            checks.append(("wyman2021 equals restir (static scene)", partial(_wyman_equals_restir, g)))
        if static and "tokuyoshi2024" in methods and "rel_mean_error" in g:
            checks.append(("tokuyoshi2024 shows no luminance bias (static scene)", partial(_no_luminance_bias, g)))
        if {"tokuyoshi2024", "tokuyoshi2024-rgb"} <= methods and "rel_mean_error" in g:
            checks.append(("tokuyoshi2024-rgb keeps the luminance of tokuyoshi2024", partial(_rgb_keeps_luminance, g)))
        if "bitterli2020" in methods and "rel_mean_error" in g:
            checks.append(("bitterli2020 darkens", partial(_bitterli_darkens, g)))
        for claim, check in checks:
            found = check()
            if found is not None:
                ok, text = found
                out.append({"scene": scene, "backend": backend, "claim": claim, "params": name, "ok": ok,
                            "text": f"{text}; {name})"})
    return out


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
                                         "text": v["text"], "cls": {True: "ok", False: "bad", None: "unsure"}[v["ok"]]})
    marks = lambda r, m: sum(c["mark"] == m for cs in r["cells"].values() for c in cs)  # noqa: E731
    table = sorted(rows.values(), key=lambda r: (-marks(r, "✗"), -marks(r, "?"), r["claim"], r["params"]))
    for r in table:
        r["cells"] = [r["cells"][s] for s in scenes]
    backends = sorted({v["backend"] for v in items})
    return {"scenes": scenes, "rows": table, "counts": {m: sum(MARK[v["ok"]] == m for v in items) for m in MARK.values()},
            "legend": ", ".join(f"{b[:1]} {b}" for b in backends)}
