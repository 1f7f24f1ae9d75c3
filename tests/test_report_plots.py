"""The report's plots on synthetic results frames: seed intervals drawn as error bars of the right
size (none with one seed, and the caption says so), trends as one panel per scene."""

import io
import json
import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest
from scipy import stats

from reports.context import DEFAULT_PARAMS
from reports.sections import seed_intervals
from reports.sections.overview import summary_frame
from reports.sections.plots import draw_accuracy
from reports.sections.sweep import analyse_all
from reports.sections.trends import small_multiples

RMSPE = {"restir": [0.31, 0.27, 0.35], "bitterli2020": [0.22]}  # three seeds, and one


def wide_frame() -> pd.DataFrame:
    rows = []
    for method, values in RMSPE.items():
        for seed, v in enumerate(values):
            rows.append(
                {
                    "scene": "cornell",
                    "backend": "embree",
                    "method": method,
                    "params": DEFAULT_PARAMS,
                    "seed": seed,
                    "status": "ok",
                    "rmspe": v,
                    "ms_frame": 1.0 + seed * 0.01 + (method == "restir"),
                }
            )
    return pd.DataFrame(rows)


def t_half_width(values) -> float:
    """The two-sided 95 % Student t interval's half-width, computed here from its definition."""
    v = np.asarray(values, float)
    return stats.t.ppf(0.975, len(v) - 1) * v.std(ddof=1) / math.sqrt(len(v))


def test_three_seeds_draw_a_bar_of_the_t_interval_and_one_seed_none():
    rows = summary_frame(wide_frame())
    fig, ax = plt.subplots()
    drawn = dict(zip(sorted(RMSPE), draw_accuracy(ax, rows, "ms_frame", "rmspe", 100.0)))
    (bars,) = drawn["restir"].lines[2]
    (segment,) = bars.get_segments()
    (x0, lo), (x1, hi) = segment
    assert x0 == x1 and (lo + hi) / 2 == pytest.approx(100 * np.mean(RMSPE["restir"]))
    assert (hi - lo) / 2 == pytest.approx(100 * t_half_width(RMSPE["restir"]), rel=1e-9)
    assert drawn["bitterli2020"].lines[2] == ()  # one seed: no bar, not a zero-length one
    svg = io.StringIO()
    fig.savefig(svg, format="svg")
    plt.close(fig)
    assert 'id="seed-ci-restir"' in svg.getvalue() and "seed-ci-bitterli2020" not in svg.getvalue()
    assert seed_intervals.caption(rows, "rmspe") == (
        "bars: 95 % t interval of the mean over 1–3 seeds; points with one seed have none"
    )
    one = rows[rows.method == "bitterli2020"]
    assert seed_intervals.caption(one, "rmspe") == "one seed per point: no seed interval to draw"


def test_seed_interval_is_the_verdicts_interval():
    mean, half = seed_intervals.interval([0.31, float("nan"), 0.27, None, 0.35])  # non-finite skipped
    assert mean == pytest.approx(0.31) and half == pytest.approx(t_half_width([0.31, 0.27, 0.35]))
    assert math.isnan(seed_intervals.interval([0.4])[1])


def test_trends_draw_one_panel_per_scene(tmp_path):
    h = pd.DataFrame(
        [
            {"run_id": run, "scene": scene, "backend": "embree", "method": method, "value": v}
            for run in (1, 2, 3)
            for scene in ("cornell", "vpl_room", "petit_coin", "many_lights", "sky_and_sun")
            for method, v in (("restir", 0.3 + run * 0.01), ("bitterli2020", 0.2))
        ]
    )
    path = tmp_path / "t.svg"
    assert small_multiples(h, "RMSPE", path) == 5
    svg = path.read_text()  # matplotlib writes each text's string as a comment beside its glyphs
    assert all(f"<!-- {s} -->" in svg for s in h.scene.unique())


def test_sweep_plots_draw_the_seed_interval_of_each_setting(tmp_path):
    wide = wide_frame()
    other = wide[wide.method == "restir"].assign(
        params=json.dumps({**json.loads(DEFAULT_PARAMS), "spatial_k": 3}, sort_keys=True),
        rmspe=lambda d: d.rmspe * 0.8,
        ms_frame=lambda d: d.ms_frame * 1.5,
    )
    wide = pd.concat([wide, other], ignore_index=True).assign(flip=0.05, rays_per_pixel=lambda d: d.ms_frame)
    rows = summary_frame(wide).assign(resolution="24x16")
    (group,) = analyse_all(rows, lambda name: (tmp_path / name, name))
    by_title = {p["title"]: p for p in group["plots"]}
    assert by_title["RMSPE vs ms_frame"]["note"] == (
        "bars: 95 % t interval of the mean over 1–3 seeds; points with one seed have none"
    )
    svg = (tmp_path / by_title["RMSPE vs ms_frame"]["url"]).read_text()
    assert 'id="seed-ci-restir"' in svg and "seed-ci-bitterli2020" not in svg
