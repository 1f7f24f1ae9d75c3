"""The report's verdicts test per-seed differences (pipeline/analysis/significance.py): the
t-test's arithmetic, its false-positive rate under the null, and how the report words each state."""
from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from pipeline.analysis.significance import ALPHA, one_sample, paired_difference
from pipeline.analysis import verdicts as verdicts_mod
from reports.context import DEFAULT_PARAMS
from reports.sections.overview import params_label


def verdicts(rows):
    return verdicts_mod.verdicts(rows, DEFAULT_PARAMS, params_label)


def test_paired_difference_arithmetic():
    d = paired_difference({0: 1.0, 1: 2.0, 2: 3.0, 9: 7.0}, {0: 0.5, 1: 1.4, 2: 2.6, 5: 0.0})   # seeds 9, 5 unpaired
    assert d.seeds == 3 and d.mean == pytest.approx(0.5)
    assert d.stderr == pytest.approx(0.1 / np.sqrt(3))
    assert d.p == pytest.approx(2 * stats.t.sf(0.5 / (0.1 / np.sqrt(3)), df=2))
    assert d.state() == "higher" and "3 seeds" in d.describe()


def test_edge_cases():
    assert paired_difference({0: 1.0}, {1: 1.0}) is None
    one = paired_difference({0: 1.0}, {0: 0.2})
    assert one.state() == "untested" and "1 seed, untested" in one.describe()
    same = paired_difference({0: 1.0, 1: 2.0}, {0: 1.0, 1: 2.0})          # wyman2021 == restir, bit for bit
    assert same.state() == "inconclusive"
    shift = paired_difference({0: 1.0, 1: 2.0}, {0: 1.5, 1: 2.5})         # every seed the same nonzero shift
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
    return pd.DataFrame([{"scene": "s", "backend": "embree", "params": DEFAULT_PARAMS, "status": "ok", **r} for r in rows])


def test_verdicts_say_below_not_below_or_cannot_tell():
    clear = wide([{"method": m, "seed": s, "rmspe": v} for s in range(3)
                  for m, v in (("tokuyoshi2024", 0.70 + 0.01 * s), ("wyman2021", 0.94 + 0.012 * s))])
    (v,) = [x for x in verdicts(clear) if "wyman2021" in x["text"]]
    assert v["ok"] is True and "tokuyoshi2024 below wyman2021" in v["text"] and "3 seeds" in v["text"]
    noisy = wide([{"method": m, "seed": s, "rmspe": v} for s, (a, b) in enumerate(((0.6, 2.5), (1.2, 0.3)))
                  for m, v in (("tokuyoshi2024", a), ("wyman2021", b))])
    (v,) = verdicts(noisy)
    assert v["ok"] is None and "not distinguishable from" in v["text"]
    worse = wide([{"method": m, "seed": s, "abs_leak": v} for s in range(3)
                  for m, v in (("tokuyoshi2024-rgb", 0.3 + 0.01 * s), ("tokuyoshi2024", 0.1 + 0.011 * s))])
    (v,) = verdicts(worse)
    assert v["ok"] is False and "tokuyoshi2024-rgb NOT below tokuyoshi2024 in colour leak" in v["text"]
    dark = wide([{"method": "bitterli2020", "seed": 0, "rel_mean_error": -0.05}])
    (v,) = verdicts(dark)
    assert v["ok"] is None and "bitterli2020 darkens" in v["text"] and "untested" in v["text"]
    assert json.loads(DEFAULT_PARAMS)   # the label "defaults" comes from the same parameters


@pytest.mark.parametrize("animated, differ, expect", [(False, False, True), (False, True, False), (True, True, None),
                                                      (None, False, None)])
def test_wyman2021_equals_restir_verdict_only_in_static_scenes(animated, differ, expect):
    """METHODS.md: same image per seed in a static scene under the default schedule. Animated or
    unknown scenes get no such verdict."""
    rows = wide([{"method": m, "seed": s, "rmspe": 0.5 + 0.1 * s + (0.01 if differ and m == "wyman2021" else 0),
                  "animated": animated} for s in range(2) for m in ("wyman2021", "restir")])
    found = [v for v in verdicts(rows) if "restir in a static scene" in v["text"]]
    if expect is None:
        assert not found
    else:
        (v,) = found
        assert v["ok"] is expect and ("equals" if expect else "does NOT equal") in v["text"]


def test_luminance_verdicts_of_tokuyoshi2024_and_its_rgb_variant():
    """Luminance bias is judged against restir's (unbiased) on the same seeds and reference, so a
    reference whose own mean is off (here by -0.3%, common to every seed) is no bias of the method."""
    ref_error = -0.003
    def rows(shift, rgb_extra):
        return wide([{"method": m, "seed": s, "animated": False,
                      "rel_mean_error": ref_error + e + (shift if m != "restir" else 0) + (rgb_extra if m == "tokuyoshi2024-rgb" else 0)}
                     for s, e in enumerate((0.0004, -0.0006, 0.0001)) for m in ("restir", "tokuyoshi2024", "tokuyoshi2024-rgb")])
    texts = {v["text"].split(" (")[0]: v["ok"] for v in verdicts(rows(0.0, 0.0))}
    assert texts["tokuyoshi2024 shows no luminance bias"] is True
    assert texts["tokuyoshi2024-rgb keeps the luminance of tokuyoshi2024"] is True
    texts = {v["text"].split(" (")[0]: v["ok"] for v in verdicts(rows(-0.05, 0.01))}
    (biased,) = [ok for t, ok in texts.items() if t.startswith("tokuyoshi2024 is biased in luminance")]
    assert biased is False
    assert texts["tokuyoshi2024-rgb does NOT keep the luminance of tokuyoshi2024"] is False
    moving = rows(0.0, 0.0).assign(animated=True)    # temporal delay: no unbiasedness claim in an animated scene
    assert not [v for v in verdicts(moving) if "luminance bias" in v["text"]]


def test_bitterli_darkening_is_judged_against_restir():
    common = [0.01, -0.02, 0.005]    # the reference's and the seeds' shared error
    rows = wide([{"method": m, "seed": s, "rel_mean_error": c + (-0.04 + 0.002 * s if m == "bitterli2020" else 0)}
                 for s, c in enumerate(common) for m in ("restir", "bitterli2020")])
    (v,) = [x for x in verdicts(rows) if "bitterli2020" in x["text"]]
    assert v["ok"] is True and "bitterli2020 darkens" in v["text"] and "vs restir's" in v["text"]


def test_verdict_matrix_puts_failures_first_and_keeps_every_backend():
    from pipeline.analysis.verdicts import verdict_matrix
    items = [{"scene": "a", "backend": "embree", "claim": "c1", "params": "defaults", "ok": True, "text": "t1"},
             {"scene": "b", "backend": "vulkan", "claim": "c1", "params": "defaults", "ok": None, "text": "t2"},
             {"scene": "a", "backend": "embree", "claim": "c2", "params": "defaults", "ok": False, "text": "t3"},
             {"scene": "a", "backend": "vulkan", "claim": "c2", "params": "defaults", "ok": True, "text": "t4"}]
    m = verdict_matrix(items)
    assert m["scenes"] == ["a", "b"] and m["counts"] == {"✓": 2, "✗": 1, "?": 1}
    assert [r["claim"] for r in m["rows"]] == ["c2", "c1"]                 # the row with a ✗ first
    c2_a = m["rows"][0]["cells"][0]
    assert [(c["short"], c["mark"], c["text"]) for c in c2_a] == [("e", "✗", "t3"), ("v", "✓", "t4")]
    assert m["rows"][1]["cells"][1][0]["mark"] == "?" and "e embree" in m["legend"]
