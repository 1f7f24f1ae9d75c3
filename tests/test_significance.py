"""The report's verdicts test per-seed differences (pipeline/analysis/significance.py): the
t-test's arithmetic, its false-positive rate under the null, and how the report words each state."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from pipeline.analysis import verdicts as verdicts_mod
from pipeline.analysis.significance import (
    ALPHA,
    POWER,
    bh_adjusted,
    minimum_detectable_effect,
    one_sample,
    paired_difference,
)
from reports.context import DEFAULT_PARAMS
from reports.sections.overview import params_label


def verdicts(rows):
    return verdicts_mod.verdicts(rows, DEFAULT_PARAMS, params_label)


def test_paired_difference_arithmetic():
    d = paired_difference({0: 1.0, 1: 2.0, 2: 3.0, 9: 7.0}, {0: 0.5, 1: 1.4, 2: 2.6, 5: 0.0})  # seeds 9, 5 unpaired
    assert d.seeds == 3 and d.mean == pytest.approx(0.5)
    assert d.stderr == pytest.approx(0.1 / np.sqrt(3))
    assert d.p == pytest.approx(2 * stats.t.sf(0.5 / (0.1 / np.sqrt(3)), df=2))
    assert d.state() == "higher" and "3 seeds" in d.describe()


def test_edge_cases():
    assert paired_difference({0: 1.0}, {1: 1.0}) is None
    one = paired_difference({0: 1.0}, {0: 0.2})
    assert one.state() == "untested" and "1 seed, untested" in one.describe()
    same = paired_difference({0: 1.0, 1: 2.0}, {0: 1.0, 1: 2.0})  # wyman2021 == restir, bit for bit
    assert same.state() == "inconclusive"
    shift = paired_difference({0: 1.0, 1: 2.0}, {0: 1.5, 1: 2.5})  # every seed the same nonzero shift
    assert shift.state() == "lower" and shift.p == 0.0
    assert paired_difference({0: np.nan, 1: 2.0}, {0: 1.0, 1: 1.0}).seeds == 1
    assert one_sample({0: -0.05, 1: -0.06, 2: -0.04}).state() == "lower"


@pytest.mark.parametrize("seeds", [2, 4, 8])
def test_false_positive_rate_under_the_null_is_alpha(seeds):
    """Two methods with the same score distribution (pairs correlated, as with shared seeds):
    'lower' or 'higher' in ALPHA of the trials, within 4 binomial standard errors. A z-test in
    place of the t-test would flag ~0.3 of the 2-seed trials."""
    rng = np.random.default_rng(20261214)
    trials = 4000
    hits = 0
    for _ in range(trials):
        common = rng.normal(1.0, 0.3, seeds)
        a = dict(enumerate(common + rng.normal(0, 0.05, seeds)))
        b = dict(enumerate(common + rng.normal(0, 0.05, seeds)))
        hits += paired_difference(a, b).state() in ("lower", "higher")
    rate, se = hits / trials, np.sqrt(ALPHA * (1 - ALPHA) / trials)
    assert abs(rate - ALPHA) < 4 * se, rate


def wide(rows):
    return pd.DataFrame(
        [{"scene": "s", "backend": "embree", "params": DEFAULT_PARAMS, "status": "ok", **r} for r in rows]
    )


def test_verdicts_say_below_not_below_or_cannot_tell():
    clear = wide(
        [
            {"method": m, "seed": s, "rmspe": v}
            for s in range(3)
            for m, v in (("tokuyoshi2024", 0.70 + 0.01 * s), ("wyman2021", 0.94 + 0.012 * s))
        ]
    )
    (v,) = [x for x in verdicts(clear) if "wyman2021" in x["text"]]
    assert v["ok"] is True and "tokuyoshi2024 below wyman2021" in v["text"] and "3 seeds" in v["text"]
    noisy = wide(
        [
            {"method": m, "seed": s, "rmspe": v}
            for s, (a, b) in enumerate(((0.6, 2.5), (1.2, 0.3)))
            for m, v in (("tokuyoshi2024", a), ("wyman2021", b))
        ]
    )
    (v,) = verdicts(noisy)
    assert v["ok"] is None and "cannot tell whether tokuyoshi2024 is below wyman2021" in v["text"]
    assert "detectable with 80% power" in v["text"] and v["mde"] > abs(v["effect"])
    worse = wide(
        [
            {"method": m, "seed": s, "abs_leak": v}
            for s in range(3)
            for m, v in (("tokuyoshi2024-rgb", 0.3 + 0.01 * s), ("tokuyoshi2024", 0.1 + 0.011 * s))
        ]
    )
    (v,) = verdicts(worse)
    assert v["ok"] is False and "tokuyoshi2024-rgb NOT below tokuyoshi2024 in colour leak" in v["text"]
    dark = wide([{"method": "bitterli2020", "seed": 0, "rel_mean_error": -0.05}])
    (v,) = verdicts(dark)
    assert v["ok"] is None and "bitterli2020 darkens" in v["text"] and "untested" in v["text"]
    assert json.loads(DEFAULT_PARAMS)  # the label "defaults" comes from the same parameters


@pytest.mark.parametrize(
    "animated, differ, expect", [(False, False, True), (False, True, False), (True, True, None), (None, False, None)]
)
def test_wyman2021_equals_restir_verdict_only_in_static_scenes(animated, differ, expect):
    """docs/spec.md: same image per seed in a static scene under the default schedule. Animated or
    unknown scenes get no such verdict."""
    rows = wide(
        [
            {
                "method": m,
                "seed": s,
                "rmspe": 0.5 + 0.1 * s + (0.01 if differ and m == "wyman2021" else 0),
                "animated": animated,
            }
            for s in range(2)
            for m in ("wyman2021", "restir")
        ]
    )
    found = [v for v in verdicts(rows) if "restir in a static scene" in v["text"]]
    if expect is None:
        assert not found
    else:
        (v,) = found
        assert v["ok"] is expect and ("equals" if expect else "does NOT equal") in v["text"]


def test_luminance_verdicts_of_tokuyoshi2024_and_its_rgb_variant():
    """Luminance bias is judged against restir's (unbiased) on the same seeds and reference, so a
    reference whose own mean is off (here by -0.3%, common to every seed) is no bias of the method.
    "No bias" is an equivalence (TOST within +-0.5%): per-seed spread 0.05% on 3 seeds shows it."""
    ref_error = -0.003

    def rows(shift, rgb_extra, spread=1.0, params=DEFAULT_PARAMS):
        return wide(
            [
                {
                    "method": m,
                    "seed": s,
                    "animated": False,
                    "params": params,
                    "rel_mean_error": ref_error
                    + spread * e
                    + (shift if m != "restir" else 0)
                    + (rgb_extra if m == "tokuyoshi2024-rgb" else 0),
                }
                for s, e in enumerate((0.0004, -0.0006, 0.0001))
                for m in ("restir", "tokuyoshi2024", "tokuyoshi2024-rgb")
            ]
        )

    texts = {v["text"].split(" (")[0]: v["ok"] for v in verdicts(rows(0.0, 0.0))}
    assert texts["tokuyoshi2024 shows no luminance bias beyond ±0.5%"] is True
    assert texts["tokuyoshi2024-rgb keeps the luminance of tokuyoshi2024"] is True
    texts = {v["text"].split(" (")[0]: v["ok"] for v in verdicts(rows(-0.05, 0.01))}
    (biased,) = [(t, ok) for t, ok in texts.items() if t.startswith("tokuyoshi2024 is biased in luminance")]
    assert biased[1] is False and "balance heuristic" in biased[0] and "unexplained" not in biased[0]
    assert texts["tokuyoshi2024-rgb does NOT keep the luminance of tokuyoshi2024"] is False
    moving = rows(0.0, 0.0).assign(animated=True)  # temporal delay: no unbiasedness claim in an animated scene
    assert not [v for v in verdicts(moving) if "luminance bias" in v["text"]]


def luminance_verdict(rows):
    (v,) = [v for v in verdicts(rows) if v["claim"].startswith("tokuyoshi2024 shows no luminance bias")]
    return v


def bias_rows(shift, noise, seeds=8, params=DEFAULT_PARAMS, seed=5):
    rng = np.random.default_rng(seed)
    return wide(
        [
            {
                "method": m,
                "seed": s,
                "animated": False,
                "params": params,
                "rel_mean_error": c + (shift + n if m == "tokuyoshi2024" else 0),
            }
            for s, (c, n) in enumerate(zip(rng.normal(0, 0.01, seeds), rng.normal(0, noise, seeds)))
            for m in ("restir", "tokuyoshi2024")
        ]
    )


def test_not_rejecting_a_bias_is_cannot_tell_never_a_check_mark():
    """0.1% true bias, per-seed noise 2% on 8 seeds: neither equivalence within 0.5% nor a
    difference is shown, so '?' with how large a bias the seeds would have detected."""
    v = luminance_verdict(bias_rows(0.001, 0.02))
    assert v["ok"] is None and v["text"].startswith("cannot tell whether tokuyoshi2024 is biased")
    assert v["seeds"] == 8 and v["mde"] == pytest.approx(
        minimum_detectable_effect(v["high"] - v["effect"], 7) / stats.t.ppf(0.975, 7), rel=1e-9
    )
    assert f"±{100 * v['mde']:.1f}%" in v["text"] and v["low"] < v["effect"] < v["high"]


def test_a_contradiction_names_the_documented_cause_only_where_its_premise_holds():
    biased = bias_rows(-0.02, 0.002)
    v = luminance_verdict(biased)
    assert v["ok"] is False and "balance heuristic" in v["text"]
    constant = json.dumps({**json.loads(DEFAULT_PARAMS), "mis": "1/M"}, sort_keys=True)
    v = luminance_verdict(bias_rows(-0.02, 0.002, params=constant))
    assert v["ok"] is False and "unexplained" in v["text"] and "mis=1/M" in v["text"]


def test_bh_adjusted_matches_the_step_up_rule():
    """Closed form: p sorted 0.001, 0.01, 0.03, 0.04, 0.2 (m = 5): m p_(k) / k = 0.005, 0.025,
    0.05, 0.05, 0.2; the running minimum from the top leaves them as they are. NaN is no hypothesis."""
    q = bh_adjusted([0.04, 0.001, float("nan"), 0.2, 0.03, 0.01])
    assert np.isnan(q[2])
    assert [q[i] for i in (1, 5, 4, 0, 3)] == pytest.approx([0.005, 0.025, 0.05, 0.05, 0.2])
    assert bh_adjusted([0.02, 0.021]) == pytest.approx([0.021, 0.021])  # the step-up: both at 2 p_(2) / 2


def test_bh_keeps_the_false_discovery_rate_and_finds_the_real_effects():
    """20 paired differences on 8 seeds a trial, 5 with a true effect of 5 standard errors and 15
    null: the mean share of false claims among the significant (FDP) is at most ALPHA * 15/20
    (BH under independence), within 4 standard errors of the simulation, and most real effects
    are found; the uncorrected t-tests' FDP is above it."""
    rng = np.random.default_rng(14)
    trials, n, effect = 400, 8, 5.0 / np.sqrt(8)
    fdp, fdp_raw, found = [], [], []
    for _ in range(trials):
        true = np.r_[np.full(5, effect), np.zeros(15)]
        p = np.array(
            [paired_difference(dict(enumerate(rng.normal(mu, 1.0, n))), dict(enumerate(np.zeros(n)))).p for mu in true]
        )
        sig, sig_raw = np.array(bh_adjusted(p)) <= ALPHA, p <= ALPHA
        fdp.append((sig & (true == 0)).sum() / max(sig.sum(), 1))
        fdp_raw.append((sig_raw & (true == 0)).sum() / max(sig_raw.sum(), 1))
        found.append(sig[:5].mean())
    fdp = np.array(fdp)
    assert fdp.mean() <= ALPHA * 15 / 20 + 4 * fdp.std() / np.sqrt(trials), fdp.mean()
    assert np.mean(fdp_raw) > fdp.mean() and np.mean(found) > 0.5


def test_tost_shows_equivalence_inside_the_margin_at_its_stated_size():
    """TOST at ALPHA: with the true mean on the margin it claims equivalence in at most ALPHA of
    the trials (its size), with the true mean 0 and a standard error a fifth of the margin almost
    always (the power: P(|t + 5| ... ) ~ 1 - 2 P(T_7 > 5 - 1.89) ~ 0.97)."""
    rng = np.random.default_rng(7)
    trials, n, margin = 3000, 8, 0.005
    sd = margin / 5 * np.sqrt(n)
    on_margin = np.mean(
        [one_sample(dict(enumerate(rng.normal(margin, sd, n)))).tost_p(margin) <= ALPHA for _ in range(trials)]
    )
    inside = np.mean(
        [one_sample(dict(enumerate(rng.normal(0.0, sd, n)))).tost_p(margin) <= ALPHA for _ in range(trials)]
    )
    assert on_margin <= ALPHA + 4 * np.sqrt(ALPHA * (1 - ALPHA) / trials), on_margin
    assert inside > 0.9, inside
    exact = one_sample({0: 0.001, 1: 0.001})  # no spread: inside the margin or not, certainly
    assert exact.tost_p(margin) == 0.0 and one_sample({0: 0.01, 1: 0.01}).tost_p(margin) == 1.0


@pytest.mark.parametrize("seeds", [3, 8, 16])
def test_minimum_detectable_effect_has_the_stated_power(seeds):
    """A true mean equal to mde(sigma / sqrt(n), n - 1) is rejected by the two-sided t-test at
    ALPHA in POWER of the trials (within 4 binomial standard errors); large df gives the normal
    formula (z_0.975 + z_0.8) se = 2.80 se."""
    rng = np.random.default_rng(seeds)
    trials, sigma = 4000, 0.01
    mde = minimum_detectable_effect(sigma / np.sqrt(seeds), seeds - 1)
    hits = np.mean([one_sample(dict(enumerate(rng.normal(mde, sigma, seeds)))).p < ALPHA for _ in range(trials)])
    assert abs(hits - POWER) < 4 * np.sqrt(POWER * (1 - POWER) / trials), (hits, mde)
    assert minimum_detectable_effect(1.0, 100000) == pytest.approx(2.8016, abs=1e-3)
    assert minimum_detectable_effect(1.0, 0) == float("inf")


def test_bitterli_darkening_is_judged_against_restir():
    common = [0.01, -0.02, 0.005]  # the reference's and the seeds' shared error
    rows = wide(
        [
            {"method": m, "seed": s, "rel_mean_error": c + (-0.04 + 0.002 * s if m == "bitterli2020" else 0)}
            for s, c in enumerate(common)
            for m in ("restir", "bitterli2020")
        ]
    )
    (v,) = [x for x in verdicts(rows) if "bitterli2020" in x["text"]]
    assert v["ok"] is True and "bitterli2020 darkens" in v["text"] and "vs restir's" in v["text"]


def test_verdict_matrix_puts_failures_first_and_keeps_every_backend():
    from pipeline.analysis.verdicts import verdict_matrix

    items = [
        {"scene": "a", "backend": "embree", "claim": "c1", "params": "defaults", "ok": True, "text": "t1"},
        {"scene": "b", "backend": "vulkan", "claim": "c1", "params": "defaults", "ok": None, "text": "t2"},
        {"scene": "a", "backend": "embree", "claim": "c2", "params": "defaults", "ok": False, "text": "t3"},
        {"scene": "a", "backend": "vulkan", "claim": "c2", "params": "defaults", "ok": True, "text": "t4"},
    ]
    m = verdict_matrix(items)
    assert m["scenes"] == ["a", "b"] and m["counts"] == {"✓": 2, "✗": 1, "?": 1}
    assert [r["claim"] for r in m["rows"]] == ["c2", "c1"]  # the row with a ✗ first
    c2_a = m["rows"][0]["cells"][0]
    assert [(c["short"], c["mark"], c["text"]) for c in c2_a] == [("e", "✗", "t3"), ("v", "✓", "t4")]
    assert m["rows"][1]["cells"][1][0]["mark"] == "?" and "e embree" in m["legend"]
