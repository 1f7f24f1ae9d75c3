"""pipeline.analysis.pareto and talk_table on hand-made frames (no renders)."""

import math

import numpy as np
import pandas as pd
import pytest

from pipeline.analysis import pareto, talk_table


def frame(rows):
    return pd.DataFrame(rows, columns=["method", "params", "rmspe", "flip", "ms_frame", "rays_per_pixel"])


# a: cheap and bad, b: dearer and better, c: dominated by b, d: the most accurate, e: NaN time
SETTINGS = frame(
    [
        ("restir", "p0", 0.90, 0.30, 1.0, 1.0),
        ("wyman2021", "p0", 0.60, 0.20, 2.0, 2.0),
        ("wyman2021", "p1", 0.70, 0.25, 2.5, 1.5),
        ("tokuyoshi2024", "p0", 0.40, 0.15, 3.0, 2.0),
        ("tokuyoshi2024", "p1", 0.10, 0.05, float("nan"), 4.0),
    ]
)


def test_pareto_front_over_time():
    mask = pareto.pareto_mask(SETTINGS, "ms_frame", "rmspe")
    assert list(mask) == [True, True, False, True, False]  # NaN cost: never on the front
    front = pareto.pareto_front(SETTINGS, "ms_frame", "rmspe")
    assert list(front.ms_frame) == [1.0, 2.0, 3.0]  # cheapest first


def test_pareto_front_over_rays_differs():
    # by rays, wyman p1 (1.5 rays) is no longer dominated; tokuyoshi p1 (4 rays, 0.10) joins
    mask = pareto.pareto_mask(SETTINGS, "rays_per_pixel", "rmspe")
    assert list(mask) == [True, False, True, True, True]


def test_ties_are_all_kept():
    df = frame([("a", "x", 0.5, 0.1, 1.0, 1.0), ("b", "x", 0.5, 0.1, 1.0, 1.0), ("c", "x", 0.6, 0.1, 1.0, 1.0)])
    assert list(pareto.pareto_mask(df)) == [True, True, False]


def test_cheapest_for_targets():
    table = pareto.cheapest_for_targets(SETTINGS, [0.95, 0.65, 0.5, 0.05], "ms_frame")
    assert list(table.method[:3]) == ["restir", "wyman2021", "tokuyoshi2024"]
    assert list(table.ms_frame[:3]) == [1.0, 2.0, 3.0]
    assert table.method[3] is None and math.isnan(table.ms_frame[3])  # nothing reaches 5%
    by_rays = pareto.cheapest_for_targets(SETTINGS, [0.75, 0.2], "rays_per_pixel")
    assert list(by_rays.method) == ["wyman2021", "tokuyoshi2024"]
    assert list(by_rays.params) == ["p1", "p1"]  # NaN time does not matter by rays


def test_choose_targets_inside_the_range():
    targets = pareto.choose_targets(SETTINGS.rmspe)
    assert len(targets) == 3 and targets == sorted(targets, reverse=True)
    assert all(0.1 < t < 0.9 for t in targets)
    assert pareto.choose_targets([float("nan")]) == []


def test_equal_time_and_equal_error():
    anchor = pareto.anchor_row(SETTINGS, "wyman2021", "p0")  # 2.0 ms, 60%
    et = pareto.equal_time(SETTINGS, anchor, tolerance=0.3).set_index("method")
    assert et.loc["wyman2021", "params"] == "p0" and et.loc["wyman2021", "error_ratio"] == 1.0
    assert np.isnan(et.loc["restir", "rmspe"])  # 1.0 ms is outside 2.0 +- 30%
    assert np.isnan(et.loc["tokuyoshi2024", "rmspe"])  # 3.0 ms: outside too
    ee = pareto.equal_error(SETTINGS, anchor, tolerance=0.1).set_index("method")
    assert ee.loc["tokuyoshi2024", "ms_frame"] == 3.0 and ee.loc["tokuyoshi2024", "cost_ratio"] == 1.5
    assert np.isnan(ee.loc["restir", "ms_frame"])  # restir never gets to 66%
    assert pareto.anchor_row(SETTINGS, "nosuch", "p0") is None


def test_talk_table_ratios():
    """One seed a method: each figure its own value (no interval to state), the ratios beside the
    talk's, the leak scenes in the talk's order (vpl_room, its kind, first)."""
    rows = pd.DataFrame(
        [
            ("petit_coin", "wyman2021", 0, 0.80, 10.0, -0.01, np.nan),
            ("petit_coin", "tokuyoshi2024", 0, 0.60, 11.0, 0.0, np.nan),
            ("colour_leak", "bitterli2020", 0, 0.15, 5.0, -0.12, 0.0),
            ("colour_leak", "tokuyoshi2024+bitterli2020", 0, 0.16, 5.0, -0.10, 0.02),
        ],
        columns=["scene", "method", "seed", "rmspe", "ms_frame", "rel_mean_error", "leak"],
    )
    assert talk_table.needed(set(zip(rows.scene, rows.method)))
    assert not talk_table.needed({("petit_coin", "wyman2021")})
    table = {r["row"]: r for r in talk_table.interval_table(rows, {})}
    time_ratio = next(r for k, r in table.items() if "time ratio" in k)
    assert math.isclose(time_ratio["ours"].median, 1.1) and math.isclose(time_ratio["talk"], 7.86 / 7.85)
    assert talk_table.fmt_interval(time_ratio["ours"], "ratio") == "1.100 (1 seed: no interval)"
    err_ratio = next(r for k, r in table.items() if "RMSPE ratio" in k)
    assert math.isclose(err_ratio["ours"].mean, 0.75) and math.isclose(err_ratio["talk"], 0.596 / 0.803)
    added = next(r for k, r in table.items() if "added by colour leak" in k)
    assert math.isclose(added["ours"].mean, 0.01) and math.isclose(added["talk"], 0.004)
    md = talk_table.interval_markdown(list(table.values()), "test")
    assert md.count("\n") == len(table) + 1 and "0.750" in md and "80.3%" in md
    # vpl_room (the talk's kind of leak scene) comes first when the run has it; either one suffices
    vpl = rows[rows.scene == "colour_leak"].assign(scene="vpl_room")
    both = pd.concat([rows, vpl])
    rows_of = [r["row"] for r in talk_table.interval_table(both, {})]
    first_leak = next(r for r in rows_of if "added by colour leak" in r)
    assert first_leak.startswith("vpl_room") and sum("added by colour leak" in r for r in rows_of) == 2
    only_vpl = pd.concat([rows[rows.scene == "petit_coin"], vpl])
    assert talk_table.needed(set(zip(only_vpl.scene, only_vpl.method)))


def test_talk_table_intervals_pair_by_seed():
    """interval_table (bench/talk_table.py --spec): ratios and differences seed by seed, a t
    interval over the seeds, the reference's noise out of the RMSPE ratio, and the darkening
    over restir's luminance. Seed s: wyman 1.0 + 0.1 s, tokuyoshi 0.8 x that (ratio exactly 0.8
    each seed, so its interval has zero width whatever the spread of the RMSPEs)."""
    recs = []
    for s in range(4):
        e = 1.0 + 0.1 * s
        recs += [
            ("petit_coin", "wyman2021", s, e, 10.0 + s, 0.0),
            ("petit_coin", "tokuyoshi2024", s, 0.8 * e, 10.0 + s, 0.0),
            ("vpl_room", "restir", s, 0.5, 5.0, 0.001 * s),
            ("vpl_room", "bitterli2020", s, 0.46, 5.0, 0.001 * s - 0.004),
            ("vpl_room", "tokuyoshi2024+bitterli2020", s, 0.45, 5.0, 0.001 * s - 0.004),
        ]
    wide = pd.DataFrame(recs, columns=["scene", "method", "seed", "rmspe", "ms_frame", "rel_mean_error"])
    table = {r["row"]: r for r in talk_table.interval_table(wide, {"petit_coin": (0.5, 0.0), "vpl_room": (0.1, 0.001)})}
    ratio = table["petit_coin: RMSPE ratio tokuyoshi2024 / wyman2021"]["ours"]
    assert math.isclose(ratio.mean, 0.8) and ratio.interval()[1] - ratio.interval()[0] < 1e-12
    clean = next(r["ours"] for k, r in table.items() if "noise (50.0% a pixel) taken out" in k)
    want = np.mean([np.sqrt((0.8 * e) ** 2 - 0.25) / np.sqrt(e**2 - 0.25) for e in (1.0, 1.1, 1.2, 1.3)])
    assert math.isclose(clean.mean, want) and clean.mean < 0.8  # the noise floor pulls ratios to 1
    time = table["petit_coin: time ratio tokuyoshi2024 / wyman2021 (median of the seeds' ratios)"]["ours"]
    assert (time.median, time.lo, time.hi, time.n) == (1.0, 1.0, 1.0, 4)  # the same ms each seed's pair
    dark = table["vpl_room: darkening bitterli2020 (luminance over restir's, seed by seed)"]["ours"]
    want = np.mean([(1 + 0.001 * s - 0.004) / (1 + 0.001 * s) - 1 for s in range(4)])
    assert math.isclose(dark.mean, want, rel_tol=1e-9) and dark.stderr < 1e-5  # restir's spread (SE 6e-4) cancels
    against_ref = table["vpl_room: luminance bias bitterli2020 (against the reference)"]["ours"]
    assert against_ref.stderr > 0.001  # the reference's mean SE (0.1%) is in its interval
    added = table["vpl_room: RMSPE added by colour leak (tokuyoshi2024+bitterli2020 - bitterli2020)"]["ours"]
    assert math.isclose(added.mean, -0.01) and "-1.0 pp" in talk_table.fmt_interval(added, "pp")


def test_trimmed_rmspe_and_reference_noise():
    """trimmed_rmspe leaves out the given share of worst pixels (one firefly in 10^4 here);
    reference_noise reads the var channels (variance of the pixel mean) as rms relative noise."""
    ref = np.ones((100, 100, 3))
    img = ref * 1.1
    img[0, 0] = 1000.0  # a firefly
    assert talk_table.trimmed_rmspe(img, ref) == pytest.approx(0.1)
    assert talk_table.trimmed_rmspe(img, ref, share=0.0) > 9.0
    noise, mean_se = talk_table.reference_noise(ref, np.full(ref.shape, 0.04))
    assert noise == pytest.approx(0.2) and mean_se == pytest.approx(0.2 / 100)


def test_talk_table_shows_the_plain_ratio_first_and_the_trimmed_one_beside_it():
    """With the batch's firefly metrics in the rows, the plain RMSPE ratio comes first and the
    ratio without the top 0.01% of pixels right after it, both as intervals over the seeds, and
    each method's firefly share follows."""
    recs = []
    for s in range(4):
        e = 1.0 + 0.1 * s
        recs += [
            ("petit_coin", "wyman2021", s, 10 * e, e, 0.99, 10.0),
            ("petit_coin", "tokuyoshi2024", s, 9.8 * e, 0.75 * e, 0.98, 10.0),
        ]
    cols = ["scene", "method", "seed", "rmspe", "rmspe.trimmed", "firefly_share", "ms_frame"]
    table = talk_table.interval_table(pd.DataFrame(recs, columns=cols), {})
    rows = [r["row"] for r in table]
    plain = rows.index("petit_coin: RMSPE ratio tokuyoshi2024 / wyman2021")
    assert rows[plain + 1] == "petit_coin: RMSPE ratio tokuyoshi2024 / wyman2021, the top 0.01% of pixels left out"
    assert math.isclose(table[plain]["ours"].mean, 0.98) and math.isclose(table[plain + 1]["ours"].mean, 0.75)
    share = next(r for r in table if r["row"].startswith("petit_coin: share of wyman2021's squared error"))
    assert talk_table.fmt_interval(share["ours"], "pct").startswith("99.0% [99.0, 99.0]")
