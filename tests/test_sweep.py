"""`visreuse sweep`: the specs it builds, its report sections on a hand-filled store, and one
tiny end-to-end run on the real Embree backend."""

import json
import subprocess
import sys

import pandas as pd
from render_helpers import embree

from core.params import parse_sets
from pipeline.batch.jobs import expand
from pipeline.batch.sweep_spec import QUICK, VISIBILITY_REUSE, sweep_specs
from pipeline.store import Store
from reports.build import build_report


def test_sweep_specs_vary_budget_m_init_spatial_k_and_resolution():
    main, big = sweep_specs("cornell", quick=False)
    assert main.resolution == (96, 54) and big.resolution == (192, 108)
    tok = main.param_sets("tokuyoshi2024")
    assert {p["spatial_fraction"] for p in tok if p["rays"] == "fraction"} == {0.0, 0.25, 0.5, 1.0}
    assert {p["spatial_k"] for p in tok} == {1, 2, 3} and {p["m_init"] for p in tok} == {4, 8, 16, 32}
    # restir and bitterli2020 have a fixed ray count: no fraction schedule, but spatial_k and m_init
    restir = main.param_sets("restir")
    assert all(p["rays"] == "spatial" for p in restir) and len(restir) == 1 + 2 + 3
    assert len(tok) == 1 + 4 + 2 + 3
    # the larger size runs the defaults and the ray budgets only
    assert len(big.param_sets("restir")) == 1 and len(big.param_sets("wyman2021")) == 1 + 4
    custom, twice = sweep_specs("cornell", resolution=(40, 30), frames=2, seeds=2)
    assert custom.resolution == (40, 30) and twice.resolution == (80, 60)
    assert custom.frames == 2 and custom.seeds == [0, 1]


def test_sweep_expands_to_plan_methods(tmp_path):
    main, _ = sweep_specs("cornell", quick=True)
    jobs, problems = expand(main, tmp_path)
    assert not problems
    methods = {j.job.method for j in jobs} - {"reference"}
    assert methods and all(m in VISIBILITY_REUSE or m in ("restir", "bitterli2020") for m in methods)
    assert all(j.job.resolution == QUICK.resolutions[0] for j in jobs)


def _fill(store: Store, run_id: int, rows) -> None:
    for i, (scene, method, params, values) in enumerate(rows):
        key = f"k{i}"
        store.record_job(
            run_id,
            key,
            scene=scene,
            backend="embree",
            method=method,
            params=parse_sets(params),
            seed=0,
            frames=4,
            status="ok",
        )
        store.record_metrics(run_id, key, values)


def test_report_sections_from_the_store(tmp_path):
    """Sweep and talk-table sections appear from stored numbers alone (no renders)."""

    def m(rmspe, ms, rays, **kw):
        return {
            "rmspe": rmspe,
            "flip": rmspe / 4,
            "ms_frame": ms,
            "rays_per_pixel": rays,
            "rel_mean_error": kw.get("bias", 0.0),
            "leak": kw.get("leak", 0.0),
        }

    rows = [
        ("petit_coin", "wyman2021", {}, m(0.8, 10.0, 2.0)),
        ("petit_coin", "wyman2021", {"rays": "fraction", "spatial_fraction": 0.25}, m(0.9, 8.0, 1.25)),
        ("petit_coin", "tokuyoshi2024", {}, m(0.6, 10.1, 2.0)),
        ("petit_coin", "tokuyoshi2024", {"m_init": 16}, m(0.5, 14.0, 2.0)),
        ("colour_leak", "bitterli2020", {}, m(0.153, 5.0, 2.0, bias=-0.12)),
        ("colour_leak", "tokuyoshi2024+bitterli2020", {}, m(0.157, 5.0, 2.0, bias=-0.1, leak=0.01)),
    ]
    with Store(tmp_path / "s.sqlite") as store:
        run_id = store.start_run({"resolution": [64, 36]}, {"embree": "test"}, {})
        _fill(store, run_id, rows)
        store.finish_run(run_id)
    index = build_report(
        tmp_path / "s.sqlite", run_id, tmp_path / "report", sections=("overview", "sweep", "talk_table")
    )
    html = index.read_text()
    assert 'id="sweep"' in html and "Pareto front" in html and "petit_coin / embree / 64x36" in html
    assert 'id="talk-table"' in html and "0.750" in html and "+0.4 pp" in html
    assert "Equal time and equal error" in html
    # a run without a sweep or without the talk-table scenes has neither section
    with Store(tmp_path / "t.sqlite") as store:
        run_id = store.start_run({}, {}, {})
        _fill(store, run_id, rows[:1])
    html = build_report(
        tmp_path / "t.sqlite", run_id, tmp_path / "r2", sections=("overview", "sweep", "talk_table")
    ).read_text()
    assert 'id="sweep"' not in html and 'id="talk-table"' not in html


def test_sweep_command_end_to_end(tmp_path):
    embree()  # skips when the backend is not built
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "pipeline.cli",
            "sweep",
            "cornell",
            "--quick",
            "--frames",
            "2",
            "--methods",
            "restir,tokuyoshi2024",
            "--repeats",
            "2",
            "--out",
            str(tmp_path),
            "--no-progress",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    index = tmp_path / "report" / "index.html"
    assert r.stdout.strip().endswith(str(index)) and index.is_file()
    rows = pd.read_csv(tmp_path / "report" / "sweep.csv")
    assert set(rows.resolution) == {"32x18", "48x27"}
    assert rows.rmspe.notna().all() and rows.ms_frame.notna().all() and rows.rays_per_pixel.notna().all()
    fractions = {json.loads(p)["spatial_fraction"] for p in rows[rows.method == "tokuyoshi2024"].params}
    assert fractions == {0.0, 0.5, 1.0}
    assert set(rows.method) == {"restir", "tokuyoshi2024"}
    assert "Cheapest setting reaching each target RMSPE" in index.read_text()
    assert "| target RMSPE |" in (tmp_path / "report" / "sweep.md").read_text()
    assert (tmp_path / "report" / "plots" / "sweep_cornell_embree_32x18_ms_frame_rmspe.svg").is_file()
    # Two interleaved repeats of 2 frames: the median of frame 1 of each, with its interval.
    assert (rows.ms_samples == 2).all()
    assert (rows.ms_frame_lo <= rows.ms_frame).all() and (rows.ms_frame <= rows.ms_frame_hi).all()
    assert rows.ms_noisy.dtype == bool
    assert " [" in (tmp_path / "report" / "sweep.md").read_text().split("| target RMSPE |")[1]  # ms [lo–hi]
    assert len(list((tmp_path / "repeats" / "r1" / "jobs").glob("*/job.json"))) == len(rows) + 2  # + 2 references
