"""The timing statistics of bench and sweep (pipeline/analysis/timing.py): the order-statistic
interval of the median covers the true median as often as it says, whatever the distribution;
repeats interleave; a wide interval is marked noisy."""

import numpy as np

from pipeline.analysis.timing import interleaved, median_interval


def test_interval_covers_the_median_as_often_as_it_says():
    # Log-normal timings (skewed, like a shared machine's): true median exp(0) = 1. 4000 trials
    # of 15 samples; the interval [x(4), x(12)] covers with p = 0.9648 (binomial). The hit count's
    # standard error is sqrt(p (1 - p) / 4000) = 0.0029: a bound 5 SE under p cannot fail by chance.
    rng = np.random.default_rng(7)
    trials = 4000
    hits = 0
    for _ in range(trials):
        iv = median_interval(rng.lognormal(0.0, 0.5, 15))
        hits += iv.lo <= 1.0 <= iv.hi
    p = median_interval(range(15)).coverage
    assert abs(p - 0.9648) < 1e-3
    assert hits / trials >= p - 5 * np.sqrt(p * (1 - p) / trials)
    assert hits / trials <= p + 5 * np.sqrt(p * (1 - p) / trials)


def test_small_samples_say_their_coverage_and_noise():
    iv = median_interval([10.0, 10.2, 10.1])
    assert (iv.lo, iv.hi, iv.median) == (10.0, 10.2, 10.1) and iv.coverage == 0.75
    assert not iv.noisy  # 2% of the median wide
    wide = median_interval([10.0, 12.0, 11.0, 10.5, 11.5, 10.2])
    assert wide.noisy and wide.text().endswith("noisy")
    assert median_interval([5.0]).noisy  # one sample says nothing of its spread
    assert median_interval([float("nan"), 2.0, 2.0]).n == 2


def test_repeats_interleave():
    assert [c for _, c in interleaved(["A", "B"], 3)] == ["A", "B"] * 3
    assert [r for r, _ in interleaved(["A", "B"], 2)] == [0, 0, 1, 1]
