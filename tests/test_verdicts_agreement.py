"""Where the verdicts are decided (pipeline/analysis/verdicts.py) and the agreement verdicts of the
other backends (pipeline/analysis/agreement.py), on synthetic per-seed tables with fixed seeds.

Tolerances: the planted numbers sit many standard errors from every decision boundary, so each
mark is certain up to far-tail probabilities. E.g. an agreeing backend's luminance differences
have sd 0.05% over 6 seeds (se 0.02%): TOST against ±0.5% has t ~ 24 on 5 df (p ~ 1e-6, far below
the 5% BH level); a planted +2% offset is ~75 se beyond the margin; 2 seeds with sd 0.3% give
se 0.2% on 1 df (and RMSPE ratios with sd 3%, se 2%, against ±5%), TOST t ~ 2.5 (p ~ 0.12): not
shown equal, and nothing beyond the margin.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from pipeline.analysis import agreement
from pipeline.analysis.significance import ALPHA, Difference
from pipeline.analysis.verdicts import verdict_matrix, verdicts
from reports.context import DEFAULT_PARAMS
from reports.sections.overview import params_label

METHODS = ("restir", "wyman2021", "tokuyoshi2024")
RMSPE = {"restir": 0.9, "wyman2021": 0.9, "tokuyoshi2024": 0.6}


def embree_rows(seeds, rng, scene="s", params=DEFAULT_PARAMS):
    """The cross-reference backend: a seed's luck (common to every method and backend) plus
    tokuyoshi2024's lower RMSPE; wyman2021 equals restir (a static scene)."""
    rows = []
    for s in seeds:
        luck = rng.normal(0, 0.01)
        for m in METHODS:
            rmspe = RMSPE[m] * (1 + rng.normal(0, 0.02))
            rows.append(
                {
                    "scene": scene,
                    "backend": "embree",
                    "method": m,
                    "params": params,
                    "seed": s,
                    "animated": False,
                    "rel_mean_error": luck,
                    "xref.rel_mean_error": luck,
                    "rmspe": rmspe,
                }
            )
    # wyman2021 equals restir seed for seed in a static scene
    by = {(r["seed"], r["method"]): r for r in rows}
    for s in seeds:
        by[(s, "wyman2021")]["rmspe"] = by[(s, "restir")]["rmspe"]
    return rows


def other_rows(embree, backend, seeds, rng, offset=0.0, noise=0.0005, rmspe_noise=0.002):
    """Another backend: embree's numbers on the same seeds, plus its implementation's difference."""
    out = []
    for r in embree:
        if r["seed"] not in seeds:
            continue
        lum = r["xref.rel_mean_error"] + offset + rng.normal(0, noise)
        out.append(
            {
                **r,
                "backend": backend,
                "xref.rel_mean_error": lum,
                "rel_mean_error": lum,
                "xref.rmspe": r["rmspe"] * (1 + rng.normal(0, rmspe_noise)),
            }
        )
    return out


def table(rng, offset_mitsuba=0.02, cross_in_run=True):
    e = embree_rows(range(8), rng)
    rows = other_rows(e, "vulkan", range(6), rng)
    rows += other_rows(e, "mitsuba", range(6), rng, offset=offset_mitsuba)
    rows += other_rows(e, "lavapipe2", range(2), rng, noise=0.003, rmspe_noise=0.03)
    if cross_in_run:
        rows += e
    return pd.DataFrame(rows)


def agreement_marks(found):
    return {
        (v["backend"], v["claim"].split(" in ")[1].split(" (")[0]): v["ok"] for v in found if v["role"] == "agreement"
    }


def test_agreeing_backend_passes_a_planted_offset_fails_and_two_seeds_cannot_tell():
    found = verdicts(table(np.random.default_rng(3)), DEFAULT_PARAMS, params_label)
    marks = agreement_marks(found)
    assert marks[("vulkan", "mean luminance")] is True and marks[("vulkan", "RMSPE")] is True
    assert marks[("mitsuba", "mean luminance")] is False  # +2% planted: beyond ±0.5%
    assert marks[("mitsuba", "RMSPE")] is True  # the offset is in luminance only
    assert marks[("lavapipe2", "mean luminance")] is None and marks[("lavapipe2", "RMSPE")] is None
    (bad,) = [v for v in found if v["backend"] == "mitsuba" and v["ok"] is False]
    assert "mitsuba differs from embree in mean luminance beyond ±0.5%" in bad["text"]
    assert bad["effect"] == pytest.approx(0.02, abs=0.002) and bad["low"] > 0.005 and bad["seeds"] == 6
    (unsure,) = [v for v in found if v["backend"] == "lavapipe2" and "luminance" in v["claim"]]
    assert "detectable with 80% power" in unsure["text"] and unsure["mde"] > 0.005 and unsure["seeds"] == 2


def test_claims_are_decided_on_the_cross_reference_backend_only():
    rows = table(np.random.default_rng(4))
    found = verdicts(rows, DEFAULT_PARAMS, params_label)
    claims = [v for v in found if v["role"] == "claim"]
    assert claims and {v["backend"] for v in claims} == {"embree"}
    assert {v["claim"] for v in claims} >= {
        "tokuyoshi2024 below wyman2021 in RMSPE at equal rays",
        "wyman2021 equals restir (static scene)",
    }
    assert {v["backend"] for v in found if v["role"] == "agreement"} == {"vulkan", "mitsuba", "lavapipe2"}
    m = verdict_matrix(found)
    roles = [r["role"] for r in m["rows"]]
    assert roles == sorted(roles, key=lambda r: r != "claim")  # the claims' rows first
    assert m["claim_backends"] == "embree" and m["claim_seeds"] == "8"
    assert all(r["on"].startswith("embree, 8 seeds") for r in m["rows"] if r["role"] == "claim")
    # Another cross-reference: its claims, the others agree with it.
    other = verdicts(rows, DEFAULT_PARAMS, params_label, cross_reference="vulkan")
    assert {v["backend"] for v in other if v["role"] == "claim"} == {"vulkan"}
    assert all("agrees with vulkan" in v["claim"] for v in other if v["role"] == "agreement")
    # Without the cross-reference in the run: claims on every backend, nothing to agree with.
    alone = verdicts(table(np.random.default_rng(4), cross_in_run=False), DEFAULT_PARAMS, params_label)
    assert {v["backend"] for v in alone} == {"vulkan", "mitsuba", "lavapipe2"}
    assert all(v["role"] == "claim" for v in alone)


def test_the_group_agrees_only_when_every_method_does():
    """Intersection-union: one noisy method keeps the group from ✓ however well the others agree;
    the group's p is the largest of its methods' TOST p. A disagreement is Bonferroni over them."""
    rng = np.random.default_rng(5)
    e = embree_rows(range(8), rng)
    rows = other_rows(e, "vulkan", range(8), rng)
    for r in rows:
        if r["method"] == "tokuyoshi2024":
            r["xref.rel_mean_error"] += rng.normal(0, 0.02)  # se ~0.7%: not within ±0.5%
    mine, theirs = pd.DataFrame(rows), pd.DataFrame(e)
    metric = agreement.METRICS[0]
    t = agreement.group_test(mine, theirs, metric)
    assert t is not None and set(t.per_method) == set(METHODS) and t.worst == "tokuyoshi2024"
    assert t.p_equal == max(d.tost_p(metric.margin) for d in t.per_method.values())
    assert t.p_equal == t.per_method["tokuyoshi2024"].tost_p(metric.margin) > ALPHA
    assert t.per_method["restir"].tost_p(metric.margin) < 1e-4  # restir alone would agree
    assert t.p_beyond == min(1.0, 3 * min(d.beyond_p(metric.margin) for d in t.per_method.values()))
    (v,) = [
        v
        for v in verdicts(pd.concat([mine, theirs]), DEFAULT_PARAMS, params_label)
        if v["role"] == "agreement" and "luminance" in v["claim"]
    ]
    assert v["ok"] is None and "furthest tokuyoshi2024" in v["text"]


@pytest.mark.parametrize("df", [2, 7])
def test_beyond_margin_test_keeps_its_level_at_the_margin(df):
    """At a true difference of exactly the margin (the worst case of "within it"), the beyond-
    margin test rejects at most alpha of the time: 4000 trials, binomial sd 0.34%, so the rate
    stays below alpha + 4 sd."""
    rng = np.random.default_rng(df)
    margin, sd, n = 0.05, 0.03, df + 1
    rejections = 0
    for _ in range(4000):
        x = margin + rng.normal(0, sd, n)
        d = Difference(float(x.mean()), float(x.std(ddof=1) / np.sqrt(n)), n, float("nan"))
        rejections += d.beyond_p(margin) <= ALPHA
    assert rejections / 4000 <= ALPHA + 4 * np.sqrt(ALPHA * (1 - ALPHA) / 4000)
    # and a difference far beyond it is found
    far = Difference(0.2, 0.01, n, 0.0)
    assert far.beyond_p(margin) < 0.01 and Difference(0.0, 0.01, n, 1.0).beyond_p(margin) > 0.5


def test_a_schedules_luminance_claim_pairs_with_restir_under_the_default_schedule():
    """restir traces at shading, so its image is the same under every ray schedule: a `rays=fraction`
    group (no restir of its own) is judged against the defaults' restir, seed for seed. Each seed's
    luck against the reference is heavy-tailed (a rare seed +16%, as petit_coin's); paired, it
    cancels: ✓ within ±0.5%, where a test against the reference alone could not tell."""
    rng = np.random.default_rng(6)
    fraction = json.dumps({**json.loads(DEFAULT_PARAMS), "rays": "fraction", "spatial_fraction": 0.25}, sort_keys=True)
    luck = np.where(rng.random(8) < 0.15, 0.16, -0.012) + rng.normal(0, 0.005, 8)
    luck[3] = 0.16  # at least one wild seed
    rows = [
        {
            "scene": "s",
            "backend": "embree",
            "method": m,
            "params": p,
            "seed": s,
            "animated": False,
            "rel_mean_error": c + n,
        }
        for s, c in enumerate(luck)
        for m, p, n in (("restir", DEFAULT_PARAMS, 0.0), ("tokuyoshi2024", fraction, rng.normal(0, 0.001)))
    ]
    found = verdicts(pd.DataFrame(rows), DEFAULT_PARAMS, params_label)
    (v,) = [v for v in found if v["params"] == "rays=fraction, spatial_fraction=0.25"]
    assert v["ok"] is True and "vs restir's" in v["text"] and v["seeds"] == 8
    assert ("s", "embree", DEFAULT_PARAMS, "restir") in [tuple(n) for n in v["needs"]]
    alone = verdicts(pd.DataFrame([r for r in rows if r["method"] != "restir"]), DEFAULT_PARAMS, params_label)
    (v,) = alone
    assert v["ok"] is not True and "against the reference" in v["text"]
