"""The two-stage verdict design (pipeline/batch/sequential.py) and per-backend seeds: real
Embree renders of a tiny cornell; the second stage renders more seeds only for the groups whose
verdicts the first left undecided, and the report's verdicts use every seed a group has."""

from __future__ import annotations

import pytest
from tiny_specs import tiny_cornell

from pipeline.analysis.verdicts import per_seed_rows, verdicts
from pipeline.batch import sequential
from pipeline.batch import spec as spec_mod
from pipeline.batch.run import run_batch
from pipeline.store import Store
from reports.context import DEFAULT_PARAMS


def test_spec_takes_seeds_per_backend_and_a_second_stage():
    spec = spec_mod.loads(
        tiny_cornell(seeds=(0, 1)) + "[seeds_by_backend]\nvulkan = [0]\n"
        '[sequential]\nseeds = [2, 3]\nbackends = ["embree"]\n'
    )
    assert spec.seeds_for("embree") == [0, 1] and spec.seeds_for("vulkan") == [0]
    assert spec.sequential_seeds == [2, 3] and spec.sequential_backends == ["embree"]
    assert sequential.verdict_alpha(spec.raw) == 0.025 and sequential.verdict_alpha({}) == 0.05
    for bad, what in (
        ("[seeds_by_backend]\nvulkan = []\n", "seeds_by_backend"),
        ('[sequential]\nseeds = ["a"]\n', "sequential.seeds"),
        ("[sequential]\nrounds = 2\n", "rounds"),
    ):
        with pytest.raises(spec_mod.SpecError, match=what):
            spec_mod.loads(tiny_cornell() + bad)


def test_undecided_verdicts_get_the_second_stage_seeds(tmp_path):
    """One seed leaves 'bitterli2020 darkens' untested (?); the second stage adds seeds 1-4 for
    that group, and the verdict then uses 5 seeds."""
    text = tiny_cornell(seeds=(0,)) + "[sequential]\nseeds = [1, 2, 3, 4]\n"
    summary = run_batch(spec_mod.loads(text, "two-stage.toml"), tmp_path / "s.sqlite", tmp_path, progress=False)
    with Store(tmp_path / "s.sqlite") as st:
        jobs = st.jobs(summary.run_id)
        seeds = sorted(jobs[jobs.method == "bitterli2020"].seed)
        first = sorted(jobs[jobs.method == "reference"].seed)
        wide = jobs.rename(columns={"key": "job_key"}).merge(
            st.metrics_wide(summary.run_id).drop(columns=["scene", "backend", "method", "params", "seed"]),
            on="job_key",
            how="left",
        )
        found = verdicts(per_seed_rows(wide, st.scenes(summary.run_id)), DEFAULT_PARAMS, lambda p: p, alpha=0.025)
    assert first == [1000]  # the references are the first stage's
    (dark,) = [v for v in found if v["claim"] == "bitterli2020 darkens"]
    assert seeds == [0, 1, 2, 3, 4] and dark["seeds"] == 5, dark["text"]


def test_second_stage_renders_what_an_undecided_schedule_verdict_reads(tmp_path):
    """A `rays=fraction` group has no restir of its own: its luminance verdict pairs with the
    defaults' restir, so the second stage renders that restir's seeds too, and the verdict uses
    every seed of both stages (3), not the one seed of the first."""
    text = (
        tiny_cornell(seeds=(0,)).replace(
            'methods = ["restir", "bitterli2020"]', 'methods = ["restir", "tokuyoshi2024"]'
        )
        + "[sequential]\nseeds = [1, 2]\n"
        + '[sweeps.rays_fraction]\nmethods = ["tokuyoshi2024"]\nrays = ["fraction"]\nspatial_fraction = [0.25]\n'
    )
    summary = run_batch(spec_mod.loads(text, "fraction.toml"), tmp_path / "s.sqlite", tmp_path, progress=False)
    with Store(tmp_path / "s.sqlite") as st:
        jobs = st.jobs(summary.run_id)
        wide = jobs.rename(columns={"key": "job_key"}).merge(
            st.metrics_wide(summary.run_id).drop(columns=["scene", "backend", "method", "params", "seed"]),
            on="job_key",
            how="left",
        )
        rows = per_seed_rows(wide, st.scenes(summary.run_id))
        found = verdicts(rows, DEFAULT_PARAMS, lambda p: p, alpha=0.025)
    restir = jobs[(jobs.method == "restir") & (jobs.params == DEFAULT_PARAMS)]
    assert sorted(restir.seed) == [0, 1, 2]
    assert not len(jobs[(jobs.method == "restir") & (jobs.params != DEFAULT_PARAMS)])  # never under the schedule
    (v,) = [v for v in found if '"fraction"' in v["params"] and "luminance bias" in v["claim"]]
    assert v["seeds"] == 3 and "vs restir's" in v["text"], v["text"]
