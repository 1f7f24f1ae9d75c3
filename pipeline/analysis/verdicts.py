"""The report's verdicts: docs/spec.md's "facts worth a test" and the talk's claim, each checked on
a run's per-seed scores (significance.py) for every (scene, backend, parameters).

`verdicts` takes one row per ok job with the columns scene, backend, method, params (the JSON of
the full parameters), seed, animated (True / False / None: unknown) and the scores it tests
(rmspe, abs_leak, rel_mean_error); a claim whose methods or scores are missing is left out.

Claims are decided on one backend, the run's cross-reference (the spec's `cross_reference`,
Embree by default; every backend where it did not run): the backends share the random streams
and one spec, so a claim is a property of the method, not of a backend, and the cross-reference
has the most seeds. Every other backend gets agreement verdicts instead (agreement.py): does it
reproduce the cross-reference's mean luminance and RMSPE, seed for seed? Its own claim numbers
stay in the report's summary table.

Three kinds of claim, each decided by its own rule:
- difference ("below", "darkens"): ✓ where the difference in the claimed direction is
  significant after Benjamini-Hochberg over every p-value of the matrix (FDR ALPHA), ✗ where
  the opposite direction is, else ? with the minimum detectable effect at 80% power;
- equivalence ("no luminance bias"): ✓ where TOST puts the mean inside +-EQUIVALENCE_MARGIN
  (BH-adjusted as well), ✗ where a difference is significant, else ? (not rejecting is never ✓);
  a ✗ names docs/methods.md's balance-heuristic cause only where its premise holds, else it
  reads "unexplained";
- exact ("equals", "keeps"): deterministic, seed for seed;
and the agreement verdicts: ✓ where every method is within the margin (intersection-union
TOST), ✗ where some method differs by more than it (Bonferroni over the methods), else ?.
Every p-value of the matrix is one Benjamini-Hochberg family.
Each verdict is {scene, backend, claim, params (label), ok (True / False / None), text, kind,
role ("claim" / "agreement"), seeds, effect, low, high (95% CI), p, q (BH), mde, needs (the
(scene, backend, params JSON, method) groups it reads: what a second stage renders more of)}.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial

import numpy as np
import pandas as pd

from . import agreement
from .cross_reference import DEFAULT, lead_backends
from .significance import ALPHA, POWER, Difference, bh_adjusted, one_sample, paired_difference

# (better, than, metric, what it means). Not "tokuyoshi2024 below restir": in a static scene
# restir equals wyman2021 (a claim of its own below), and in an animated one restir's fresh final
# ray has no temporal delay, so neither ordering is a claim of the spec.
ORDERINGS = [
    ("tokuyoshi2024", "wyman2021", "rmspe", "in RMSPE at equal rays"),
    ("tokuyoshi2024-rgb", "tokuyoshi2024", "abs_leak", "in colour leak"),
    ("tokuyoshi2024+bitterli2020", "tokuyoshi2024", "abs_leak", "in colour leak"),
]
# The claims that matter after the denoiser (pipeline/denoise/), decided on the denoised frames'
# scores (`denoised.<metric>`, against the same reference) with the same tests, in the same BH
# family: does the lower shadow noise survive denoising, is the colour leak still ordered, and is
# bitterli2020's darkening hidden or kept.
DENOISED = "denoised."
AFTER_DENOISING = ", after denoising"
# "No bias" holds when the mean luminance error (a fraction of the reference's mean) is shown to
# lie within +-0.5% of the mean: below what a viewer sees, above the batch's noise floor.
EQUIVALENCE_MARGIN = 0.005
MARK = {True: "✓", False: "✗", None: "?"}
BIAS_CAUSE = "as chained WIS visibility under the balance heuristic with spatial reuse is (docs/methods.md)"
CROSS_REFERENCE = DEFAULT  # the spec's default cross_reference
# The ray schedule's parameters: they choose which visibility is traced afresh, which restir
# (no visibility reuse: it traces at shading) never reads, and the schedule's random numbers are
# drawn whatever the schedule (docs/methods.md), so restir's image is the same under every
# schedule and the defaults' restir is the unbiased baseline of a schedule's group too.
SCHEDULE_KEYS = ("rays", "spatial_fraction", "max_age", "max_distance")


def pct(value: float) -> str:
    return f"{100 * value:.1f}%" if value is not None and np.isfinite(value) else "–"


def by_seed(g: pd.DataFrame, method: str, metric: str) -> dict[int, float]:
    rows = g[g.method == method]
    return {int(s): float(v) for s, v in zip(rows.seed, pd.to_numeric(rows[metric], errors="coerce"))}


@dataclass
class Pending:
    """A verdict before the matrix-wide correction: its test(s) and how to word each outcome."""

    scene: str
    backend: str
    claim: str
    params: str  # label
    raw_params: dict
    kind: str  # "difference", "equivalence" or "exact"
    d: Difference | None = None
    head: str = ""  # what is compared, e.g. "(70.0% vs 94.0%: "
    words: dict = field(default_factory=dict)  # outcome -> sentence start
    ok: bool | None = None  # exact claims: decided already
    text: str = ""  # exact claims: worded already
    p_index: list[int] = field(default_factory=list)  # where its p-values sit in the family
    needs: set = field(default_factory=set)  # (scene, backend, params JSON, method) it reads
    group: agreement.GroupTest | None = None  # agreement verdicts: every method's test
    margin: float = EQUIVALENCE_MARGIN

    @property
    def role(self) -> str:
        return "agreement" if self.kind == "agreement" else "claim"


def _ordering(g, better, than, metric, what) -> Pending | None:
    d = paired_difference(by_seed(g, better, metric), by_seed(g, than, metric))
    if d is None:
        return None
    a, b = (float(np.nanmean(list(by_seed(g, m, metric).values()))) for m in (better, than))
    return Pending(
        "",
        "",
        "",
        "",
        {},
        "difference",
        d,
        f"{pct(a)} vs {pct(b)}: ",
        {
            "holds": f"{better} below {than} {what}",
            "opposite": f"{better} NOT below {than} {what}",
            "unsure": f"cannot tell whether {better} is below {than} {what}",
        },
    )


def _wyman_equals_restir(g) -> Pending | None:
    """In a static scene under the default schedule, the same image per seed (RMSPE equal)."""
    a, b = by_seed(g, "wyman2021", "rmspe"), by_seed(g, "restir", "rmspe")
    shared = sorted(set(a) & set(b))
    if not shared:
        return None
    differ = [s for s in shared if not a[s] == b[s]]
    p = Pending("", "", "", "", {}, "exact")
    p.ok = not differ
    p.text = (
        f"wyman2021 does NOT equal restir in a static scene (RMSPE different on {len(differ)} of {len(shared)} seeds"
        if differ
        else f"wyman2021 equals restir in a static scene (RMSPE equal on all {len(shared)} seeds"
    )
    p.d = Difference(0.0, 0.0, len(shared), float("nan"))
    return p


def _against_restir(
    g, method: str, restir: pd.DataFrame | None, metric: str = "rel_mean_error"
) -> tuple[Difference | None, str]:
    """method's mean luminance error less restir's, paired by seed: both are measured against the
    same reference, so the reference's own error (common to every seed, and at 1024 spp as large
    as a small bias) cancels, and so does a seed's own luck (one seed's rare bright path lifts
    both: the errors against the reference are heavy-tailed, their differences are not); restir
    is unbiased (docs/spec.md). `restir`: its rows (of this group, or of the same parameters
    under the default schedule: SCHEDULE_KEYS). Without restir: against 0, the reference's error
    included. metric: the mean error's column (`denoised.rel_mean_error` after the denoiser)."""
    mine = by_seed(g, method, metric)
    if restir is not None and not restir.empty:
        base = by_seed(restir, "restir", metric)
        a, b = (float(np.nanmean(list(x.values()))) for x in (mine, base))
        return paired_difference(mine, base), f"mean error {pct(a)} vs restir's {pct(b)}: "
    return one_sample(mine), "mean error against the reference: "


def bias_premise_holds(params: dict) -> bool:
    """docs/methods.md's cause of tokuyoshi2024's luminance bias needs varying MIS weights on a
    candidate carrying a WIS average: the balance heuristic, spatial reuse of a temporal average,
    and the default schedule (every spatial candidate traced fresh)."""
    return (
        params.get("mis") == "balance"
        and int(params.get("spatial_k", 0)) >= 1
        and int(params.get("temporal", 1)) == 1
        and params.get("rays") == "spatial"
    )


def _no_luminance_bias(g, restir) -> Pending | None:
    """tokuyoshi2024 is unbiased in luminance (static: no temporal delay), as an equivalence:
    within +-EQUIVALENCE_MARGIN of restir's mean."""
    d, what = _against_restir(g, "tokuyoshi2024", restir)
    if d is None:
        return None
    return Pending(
        "",
        "",
        "",
        "",
        {},
        "equivalence",
        d,
        what,
        {
            "holds": f"tokuyoshi2024 shows no luminance bias beyond ±{pct(EQUIVALENCE_MARGIN)}",
            "opposite": "tokuyoshi2024 is biased in luminance",
            "unsure": "cannot tell whether tokuyoshi2024 is biased in luminance",
        },
    )


def _rgb_keeps_luminance(g) -> Pending | None:
    """tokuyoshi2024-rgb keeps tokuyoshi2024's luminance, seed for seed."""
    a, b = by_seed(g, "tokuyoshi2024-rgb", "rel_mean_error"), by_seed(g, "tokuyoshi2024", "rel_mean_error")
    shared = [s for s in sorted(set(a) & set(b)) if np.isfinite(a[s]) and np.isfinite(b[s])]
    if not shared:
        return None
    worst = max(abs(a[s] - b[s]) for s in shared)
    p = Pending("", "", "", "", {}, "exact")
    p.ok = worst <= 1e-4
    p.text = (
        f"tokuyoshi2024-rgb {'keeps' if p.ok else 'does NOT keep'} the luminance of tokuyoshi2024 "
        f"(mean error equal to {worst:.1e} on {len(shared)} seeds"
    )
    p.d = Difference(worst, 0.0, len(shared), float("nan"))
    return p


def _bitterli_darkens(g, restir, metric: str = "rel_mean_error", after: str = "") -> Pending | None:
    d, what = _against_restir(g, "bitterli2020", restir, metric)
    if d is None:
        return None
    return Pending(
        "",
        "",
        "",
        "",
        {},
        "difference",
        d,
        what,
        {
            "holds": f"bitterli2020 darkens{after}",
            "opposite": f"bitterli2020 does NOT darken (it brightens){after}",
            "unsure": f"cannot tell whether bitterli2020 darkens{after}",
        },
    )


Check = tuple[str, Callable[[], "Pending | None"], list[tuple[str, str]]]  # claim, test, (params, method) read


def _checks(g, params: str, default: dict, restir: tuple[str, pd.DataFrame] | None) -> list[Check]:
    """The claims of one group; `restir`: (its params JSON, its rows), the luminance baseline."""
    methods = set(g.method)
    static = "animated" in g and (g.animated == False).all()  # noqa: E712 (None: unknown)
    checks: list[Check] = [
        (
            f"{better} below {than} {what}",
            partial(_ordering, g, better, than, metric, what),
            [(params, better), (params, than)],
        )
        for better, than, metric, what in ORDERINGS
        if {better, than} <= methods and metric in g
    ]
    base_rows = restir[1] if restir else None
    base = [(restir[0], "restir")] if restir else []
    if static and {"wyman2021", "restir"} <= methods and json.loads(params) == default:
        checks.append(
            (
                "wyman2021 equals restir (static scene)",
                partial(_wyman_equals_restir, g),
                [(params, "wyman2021"), (params, "restir")],
            )
        )
    if static and "tokuyoshi2024" in methods and "rel_mean_error" in g:
        checks.append(
            (
                "tokuyoshi2024 shows no luminance bias (static scene)",
                partial(_no_luminance_bias, g, base_rows),
                [(params, "tokuyoshi2024"), *base],
            )
        )
    if {"tokuyoshi2024", "tokuyoshi2024-rgb"} <= methods and "rel_mean_error" in g:
        checks.append(
            (
                "tokuyoshi2024-rgb keeps the luminance of tokuyoshi2024",
                partial(_rgb_keeps_luminance, g),
                [(params, "tokuyoshi2024-rgb"), (params, "tokuyoshi2024")],
            )
        )
    if "bitterli2020" in methods and "rel_mean_error" in g:
        checks.append(
            ("bitterli2020 darkens", partial(_bitterli_darkens, g, base_rows), [(params, "bitterli2020"), *base])
        )
    return checks + _denoised_checks(g, params, methods, restir)


def _denoised_checks(g, params: str, methods: set, restir: tuple[str, pd.DataFrame] | None) -> list[Check]:
    """The orderings and bitterli2020's darkening again on the denoised frames' scores, where the
    run denoised them (the spec's [denoise]); rows whose claims end in AFTER_DENOISING."""
    checks: list[Check] = [
        (
            f"{better} below {than} {what}{AFTER_DENOISING}",
            partial(_ordering, g, better, than, DENOISED + metric, what + AFTER_DENOISING),
            [(params, better), (params, than)],
        )
        for better, than, metric, what in ORDERINGS
        if {better, than} <= methods and DENOISED + metric in g and g[DENOISED + metric].notna().any()
    ]
    mean_error = DENOISED + "rel_mean_error"
    if "bitterli2020" in methods and mean_error in g and g[mean_error].notna().any():
        base = [(restir[0], "restir")] if restir else []
        darkens = partial(_bitterli_darkens, g, restir[1] if restir else None, mean_error, AFTER_DENOISING)
        checks.append((f"bitterli2020 darkens{AFTER_DENOISING}", darkens, [(params, "bitterli2020"), *base]))
    return checks


def schedule_free(params: dict, default: dict) -> dict:
    """The same parameters under the default ray schedule (SCHEDULE_KEYS)."""
    return {**params, **{k: default[k] for k in SCHEDULE_KEYS if k in default}}


def _restir_baseline(seeds: pd.DataFrame, scene: str, backend: str, params: str, default: dict):
    """(params JSON, restir's rows) of this group, else of its schedule-free parameters; None
    where neither ran restir."""
    wanted = [json.loads(params), schedule_free(json.loads(params), default)]
    rows = seeds[(seeds.scene == scene) & (seeds.backend == backend) & (seeds.method == "restir")]
    for w in wanted:
        for p, r in rows.groupby("params"):
            if json.loads(p) == w:
                return p, r
    return None


def _claims(seeds, default, label, on: set[str]) -> list[Pending]:
    out: list[Pending] = []
    for (scene, backend, params), g in seeds.groupby(["scene", "backend", "params"]):
        if backend not in on:
            continue
        restir = _restir_baseline(seeds, scene, backend, params, default)
        for claim, check, reads in _checks(g, params, default, restir):
            p = check()
            if p is not None:
                p.scene, p.backend, p.claim, p.params, p.raw_params = (
                    scene,
                    backend,
                    claim,
                    label(params),
                    json.loads(params),
                )
                p.needs = {(scene, backend, ps, m) for ps, m in reads}
                out.append(p)
    return out


def _agreement(mine, theirs, metric: agreement.Metric, cross_reference: str) -> Pending | None:
    t = agreement.group_test(mine, theirs, metric)
    if t is None:
        return None
    backend = str(mine.backend.iloc[0])
    what = f"{metric.name} within ±{pct(metric.margin)}"
    return Pending(
        "",
        backend,
        f"agrees with {cross_reference} in {metric.name} (±{pct(metric.margin)})",
        "",
        {},
        "agreement",
        t.per_method[t.worst],
        f"{len(t.per_method)} methods, furthest {t.worst}: ",
        {
            "holds": f"{backend} agrees with {cross_reference} in {what}",
            "opposite": f"{backend} differs from {cross_reference} in {metric.name} beyond ±{pct(metric.margin)}",
            "unsure": f"cannot tell whether {backend} agrees with {cross_reference} in {what}",
        },
        group=t,
        margin=metric.margin,
    )


def _agreements(seeds, label, cross_reference: str) -> list[Pending]:
    """Every other backend's group against the cross-reference's group of the same scene and
    parameters."""
    out: list[Pending] = []
    theirs = {k: g for k, g in seeds[seeds.backend == cross_reference].groupby(["scene", "params"])}
    for (scene, backend, params), mine in seeds[seeds.backend != cross_reference].groupby(
        ["scene", "backend", "params"]
    ):
        if (scene, params) not in theirs:
            continue
        for metric in agreement.METRICS:
            if metric.mine not in mine or metric.theirs not in theirs[(scene, params)]:
                continue
            p = _agreement(mine, theirs[(scene, params)], metric, cross_reference)
            if p is not None and p.group is not None:
                p.scene, p.params, p.raw_params = scene, label(params), json.loads(params)
                p.needs = {(scene, b, params, m) for m in p.group.per_method for b in (backend, cross_reference)}
                out.append(p)
    return out


def pending_verdicts(
    seeds: pd.DataFrame, default_params: str, label: Callable[[str], str], cross_reference: str = CROSS_REFERENCE
) -> list[Pending]:
    """Every claim's test (on the claim backends) and every agreement test, before the
    matrix-wide correction."""
    if seeds.empty:
        return []
    default = json.loads(default_params)
    on = lead_backends(cross_reference, seeds.backend)
    out = _claims(seeds, default, label, on)
    if on == {cross_reference}:
        out += _agreements(seeds, label, cross_reference)
    return out


def _family(pending: list[Pending]) -> list[float]:
    """The p-values of the whole matrix, one BH family: a difference claim's two-sided p; an
    equivalence claim's TOST p and its two-sided p (a contradiction is a discovery too); an
    agreement's intersection-union TOST p and its beyond-margin p."""
    ps: list[float] = []
    for v in pending:
        if v.kind == "exact" or v.d is None or v.d.seeds < 2:
            continue
        if v.kind == "agreement":
            assert v.group is not None
            tests = [v.group.p_equal, v.group.p_beyond]
        elif v.kind == "difference":
            tests = [v.d.p]
        else:
            tests = [v.d.tost_p(v.margin), v.d.p]
        v.p_index = list(range(len(ps), len(ps) + len(tests)))
        ps.extend(tests)
    return ps


def _mde(v: Pending, alpha: float) -> float:
    if v.kind == "exact" or v.d is None:
        return float("nan")
    return v.group.mde(alpha) if v.group is not None else v.d.mde(alpha)


def _bias_cause(v: Pending) -> str:
    if bias_premise_holds(v.raw_params):
        return BIAS_CAUSE
    return "unexplained: the premise of docs/methods.md's cause (balance heuristic, spatial reuse, default schedule) does not hold"


def _decide(v: Pending, q: list[float], alpha: float = ALPHA) -> tuple[bool | None, str, float]:
    """(ok, sentence, the q that decided it) of a difference, equivalence or agreement verdict."""
    d = v.d
    assert d is not None  # every claim's check sets its Difference
    unit = " pp" if v.kind != "agreement" or "luminance" in v.claim else "%"
    numbers = f"{v.head}{d.describe(suffix=unit)}"
    if d.seeds < 2:
        return None, f"{v.words['unsure']} ({numbers}", float("nan")
    mde = f"; detectable with {POWER:.0%} power: ±{pct(_mde(v, alpha))}"
    if v.kind == "difference":
        (qd,) = (q[i] for i in v.p_index)
        if qd <= alpha:
            ok = d.mean < 0
            return ok, f"{v.words['holds' if ok else 'opposite']} ({numbers}, BH q = {qd:.2g}", qd
        return None, f"{v.words['unsure']} ({numbers}, BH q = {qd:.2g}{mde}", qd
    q_equal, q_diff = (q[i] for i in v.p_index)
    test, against = ("IUT TOST", "beyond the margin") if v.kind == "agreement" else ("TOST", "different")
    if q_equal <= alpha:
        return True, f"{v.words['holds']} ({numbers}, {test} BH q = {q_equal:.2g}", q_equal
    if q_diff <= alpha:
        cause = "" if v.kind == "agreement" else f", {_bias_cause(v)}"
        return False, f"{v.words['opposite']}{cause} ({numbers}, BH q = {q_diff:.2g}", q_diff
    return (
        None,
        (
            f"{v.words['unsure']} ({numbers}; neither within ±{pct(v.margin)} "
            f"({test} BH q = {q_equal:.2g}) nor {against} (BH q = {q_diff:.2g}){mde}"
        ),
        q_diff,
    )


def per_seed_rows(wide: pd.DataFrame, scenes: pd.DataFrame | None) -> pd.DataFrame:
    """One row per ok job (one seed) of a run's jobs-with-metrics table, with abs_leak and the
    scene's `animated` flag (None where the store does not say) added: what the verdicts test."""
    w = wide[wide.status == "ok"].copy()
    for prefix in ("", DENOISED):
        if prefix + "leak" in w:
            w[prefix + "abs_leak"] = w[prefix + "leak"].abs()
    scenes = scenes if scenes is not None else pd.DataFrame()
    animated = dict(zip(scenes.name, scenes.animated)) if not scenes.empty else {}
    w["animated"] = [bool(animated[n]) if n in animated and animated[n] is not None else None for n in w.scene]
    return w


def verdicts(
    seeds: pd.DataFrame,
    default_params: str,
    label: Callable[[str], str],
    alpha: float = ALPHA,
    cross_reference: str = CROSS_REFERENCE,
) -> list[dict]:
    """label: the parameters' JSON -> what the report calls them (e.g. 'defaults'); alpha: the
    level (BH's FDR) of every decision, ALPHA / 2 per look in a two-stage run (sequential.py);
    cross_reference: the backend that decides the claims (the spec's `cross_reference`)."""
    pending = pending_verdicts(seeds, default_params, label, cross_reference)
    q = bh_adjusted(_family(pending))
    out = []
    for v in pending:
        d = v.d
        assert d is not None  # every claim's check sets its Difference
        if v.kind == "exact":
            ok, text, qv = v.ok, v.text, float("nan")
        else:
            ok, text, qv = _decide(v, q, alpha)
        lo, hi = d.interval() if v.kind != "exact" else (float("nan"), float("nan"))
        out.append(
            {
                "scene": v.scene,
                "backend": v.backend,
                "claim": v.claim,
                "params": v.params,
                "ok": ok,
                "text": f"{text}; {v.params})",
                "kind": v.kind,
                "role": v.role,
                "seeds": v.group.seeds if v.group is not None else d.seeds,
                "effect": d.mean,
                "low": lo,
                "high": hi,
                "p": d.p,
                "q": qv,
                "mde": _mde(v, alpha),
                "needs": sorted(v.needs),
            }
        )
    return out


def _seed_range(items: list[dict]) -> str:
    used = sorted({v["seeds"] for v in items if "seeds" in v})
    return (f"{used[0]}" if len(used) == 1 else f"{used[0]}-{used[-1]}") if used else "the"


def verdict_matrix(items: list[dict]) -> dict:
    """The verdicts as a table: a row per (claim, parameters), a column per scene, in each cell
    every backend's mark (✓ holds, ✗ the opposite holds, ? cannot tell) with its full text as
    the tooltip. The claims' rows first, then the agreement rows (`role`), each row saying on
    which backends and how many seeds (`on`); within each, rows with a ✗ first, then a ?."""
    scenes = sorted({v["scene"] for v in items})
    rows: dict[tuple, dict] = {}
    members: dict[tuple, list[dict]] = {}
    for v in items:
        role = v.get("role", "claim")
        key = (role, v["claim"], v["params"])
        row = rows.setdefault(
            key, {"claim": v["claim"], "params": v["params"], "role": role, "cells": {s: [] for s in scenes}}
        )
        members.setdefault(key, []).append(v)
        row["cells"][v["scene"]].append(
            {
                "backend": v["backend"],
                "short": v["backend"][:1],
                "mark": MARK[v["ok"]],
                "text": v["text"],
                "cls": {True: "ok", False: "bad", None: "unsure"}[v["ok"]],
            }
        )
    for key, row in rows.items():
        on = ", ".join(sorted({v["backend"] for v in members[key]}))
        row["on"] = f"{on}, {_seed_range(members[key])} seeds"
    marks = lambda r, m: sum(c["mark"] == m for cs in r["cells"].values() for c in cs)  # noqa: E731
    table = sorted(
        rows.values(),
        key=lambda r: (r["role"] != "claim", -marks(r, "✗"), -marks(r, "?"), r["claim"], r["params"]),
    )
    for r in table:
        r["cells"] = [r["cells"][s] for s in scenes]
    backends = sorted({v["backend"] for v in items})
    claims = [v for v in items if v.get("role", "claim") == "claim"]
    return {
        "scenes": scenes,
        "seeds": _seed_range(items),
        "claim_seeds": _seed_range(claims),
        "claim_backends": ", ".join(sorted({v["backend"] for v in claims})),
        "agreement_backends": ", ".join(sorted({v["backend"] for v in items if v.get("role") == "agreement"})),
        "rows": table,
        "counts": {m: sum(MARK[v["ok"]] == m for v in items) for m in MARK.values()},
        "legend": ", ".join(f"{b[:1]} {b}" for b in backends),
    }
