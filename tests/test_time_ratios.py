"""Time ratios seed by seed (pipeline/analysis/time_ratios.py): the per-seed ratio of two
methods' ms/frame, its median and the order-statistic interval of that median, checked in
closed form."""

import math

import pandas as pd
import pytest

from pipeline.analysis.time_ratios import per_seed_ratios, ratio_table, text, time_ratio

PARAMS = "{}"


def _rows(times: dict[str, list[float]], scene="s", backend="embree") -> pd.DataFrame:
    return pd.DataFrame(
        [
            {
                "scene": scene,
                "backend": backend,
                "method": m,
                "seed": s,
                "ms_frame": t,
                "status": "ok",
                "params": PARAMS,
            }
            for m, ts in times.items()
            for s, t in enumerate(ts)
        ]
    )


def test_ratios_are_taken_seed_by_seed():
    """A drift that slows seed s by the factor (1 + s) cancels in each seed's pair: every ratio
    is 0.9, where the mean times' ratio of a method-major order would not be."""
    base = [10.0 * (1 + s) for s in range(8)]
    rows = _rows({"restir": base, "wyman2021": [0.9 * t for t in base]})
    assert per_seed_ratios(rows, "wyman2021", "restir") == pytest.approx({s: 0.9 for s in range(8)})
    iv = time_ratio(rows, "wyman2021", "restir")
    assert (iv.median, iv.lo, iv.hi, iv.n) == pytest.approx((0.9, 0.9, 0.9, 8))


def test_the_interval_in_closed_form():
    """8 seeds with ratios 1.00, 1.01, ..., 1.07: the median is 1.035; the widest rank k with
    P(k <= B <= 8 - k) >= 95%, B ~ Binomial(8, 1/2), is k = 1 (1 - 2/256 = 99.2%; k = 2 gives
    1 - 18/256 = 93.0%), so the interval is [x_(1), x_(8)] = [1.00, 1.07]. With 12 seeds
    k = 3: 1 - 2 (1 + 12 + 66) / 4096 = 96.1% (k = 4: 85.4%), the interval [x_(3), x_(10)]."""
    ratios = [1.0 + 0.01 * s for s in range(8)]
    rows = _rows({"restir": [10.0] * 8, "tokuyoshi2024": [10.0 * r for r in ratios]})
    iv = time_ratio(rows, "tokuyoshi2024", "restir")
    assert iv.median == pytest.approx(1.035) and (iv.lo, iv.hi) == pytest.approx((1.0, 1.07))
    assert iv.coverage == pytest.approx(1 - 2 / 256)
    assert text(iv) == "1.035 [1.000, 1.070]"
    ratios12 = [1.0 + 0.01 * s for s in (5, 3, 9, 0, 11, 1, 7, 2, 10, 4, 8, 6)]  # any order
    iv = time_ratio(_rows({"restir": [4.0] * 12, "x": [4.0 * r for r in ratios12]}), "x", "restir")
    assert (iv.lo, iv.hi) == pytest.approx((1.02, 1.09))
    assert iv.coverage == pytest.approx(1 - 2 * (1 + 12 + 66) / 4096)


def test_few_seeds_state_their_coverage_and_the_table():
    """3 seeds: [min, max], coverage 1 - 2^(1-3) = 75%, said in the text. Seeds one method lacks
    are left out; the table times every method against restir, per backend and scene."""
    rows = pd.concat(
        [
            _rows({"restir": [10.0, 20.0, 30.0], "wyman2021": [11.0, 20.0, 36.0, 99.0]}),
            _rows({"restir": [5.0], "wyman2021": [6.0]}, backend="vulkan"),
        ]
    )
    iv = time_ratio(rows[rows.backend == "embree"], "wyman2021", "restir")
    assert iv.n == 3 and (iv.median, iv.lo, iv.hi) == pytest.approx((1.1, 1.0, 1.2))
    assert iv.coverage == pytest.approx(0.75) and text(iv) == "1.100 [1.000, 1.200] (75% coverage, 3 seeds)"
    table = ratio_table(rows, PARAMS)
    assert [(r["backend"], r["method"], r["baseline"]) for r in table] == [
        ("embree", "wyman2021", "restir"),
        ("vulkan", "wyman2021", "restir"),
    ]
    assert text(table[1]["ratio"]) == "1.200 (1 seed: no interval)"
    assert math.isnan(time_ratio(rows, "nosuch", "restir").median)
