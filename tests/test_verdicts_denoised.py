"""The verdicts after the denoiser (pipeline/analysis/verdicts.py, `denoised.*` scores): the same
claims, tests and power statement as the raw ones, in the same Benjamini-Hochberg family."""

from __future__ import annotations

import numpy as np
import pandas as pd

from pipeline.analysis import verdicts as verdicts_mod
from pipeline.analysis.verdicts import per_seed_rows
from reports.context import DEFAULT_PARAMS
from reports.sections.overview import params_label


def verdicts(rows):
    return verdicts_mod.verdicts(rows, DEFAULT_PARAMS, params_label)


def wide(rows):
    return pd.DataFrame(
        [{"scene": "s", "backend": "embree", "params": DEFAULT_PARAMS, "status": "ok", **r} for r in rows]
    )


def shadow_rows(denoised: bool, seeds: int = 6):
    """tokuyoshi2024 clearly below wyman2021 raw; after denoising the two differ by noise only."""
    rng = np.random.default_rng(3)
    rows = []
    for s in range(seeds):
        after = rng.normal(0.2, 0.02, 2)
        for i, (m, raw) in enumerate((("tokuyoshi2024", 0.60 + 0.01 * s), ("wyman2021", 0.80 + 0.012 * s))):
            rows.append({"method": m, "seed": s, "rmspe": raw} | ({"denoised.rmspe": after[i]} if denoised else {}))
    return wide(rows)


def test_an_ordering_is_decided_again_after_denoising():
    found = verdicts(shadow_rows(True))
    by_claim = {v["claim"]: v for v in found}
    raw = by_claim["tokuyoshi2024 below wyman2021 in RMSPE at equal rays"]
    after = by_claim["tokuyoshi2024 below wyman2021 in RMSPE at equal rays, after denoising"]
    assert raw["ok"] is True and after["ok"] is None
    assert "after denoising" in after["text"] and "detectable with 80% power" in after["text"]
    assert np.isfinite(after["q"]) and after["seeds"] == 6


def test_denoised_rows_join_the_raw_rows_bh_family():
    """More tests in the family: the raw claim's q grows once the denoised claim's p joins it."""
    (alone,) = verdicts(shadow_rows(False))
    with_denoised = {v["claim"]: v for v in verdicts(shadow_rows(True))}
    raw = with_denoised[alone["claim"]]
    assert raw["p"] == alone["p"] and raw["q"] > alone["q"]


def test_bitterli_darkening_after_denoising_is_paired_with_restirs_denoised_mean():
    common = [0.01, -0.02, 0.005, 0.0]  # the reference's error, shared by the seeds: it cancels
    rows = wide(
        [
            {
                "method": m,
                "seed": s,
                "rel_mean_error": c + (-0.04 + 0.002 * s if m == "bitterli2020" else 0),
                "denoised.rel_mean_error": c + 0.01 + (-0.03 + 0.001 * s if m == "bitterli2020" else 0),
            }
            for s, c in enumerate(common)
            for m in ("restir", "bitterli2020")
        ]
    )
    by_claim = {v["claim"]: v for v in verdicts(rows)}
    after = by_claim["bitterli2020 darkens, after denoising"]
    assert after["ok"] is True and "bitterli2020 darkens, after denoising" in after["text"]
    assert "vs restir's" in after["text"] and after["effect"] < 0


def test_colour_leak_orderings_read_the_denoised_leak_magnitude():
    rows = per_seed_rows(
        wide(
            [
                {"method": m, "seed": s, "leak": -v, "denoised.leak": -v / 2}
                for s in range(4)
                for m, v in (("tokuyoshi2024-rgb", 0.05 + 0.001 * s), ("tokuyoshi2024", 0.2 + 0.002 * s))
            ]
        ),
        None,
    )
    assert (rows["denoised.abs_leak"] == rows["denoised.leak"].abs()).all()
    by_claim = {v["claim"]: v for v in verdicts(rows)}
    after = by_claim["tokuyoshi2024-rgb below tokuyoshi2024 in colour leak, after denoising"]
    assert after["ok"] is True


def test_no_denoised_scores_no_denoised_rows():
    assert not [v for v in verdicts(shadow_rows(False)) if "after denoising" in v["claim"]]
