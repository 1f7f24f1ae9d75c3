"""`visreuse bench --quick`: the outputs exist and are well-formed. Never their values: these
are benchmarks, and a timed assertion on a shared 2-core machine is a flaky test."""

import json
import subprocess
import sys

import pandas as pd
from render_helpers import embree


def test_bench_quick_outputs(tmp_path):
    embree()
    r = subprocess.run(
        [sys.executable, "-m", "pipeline.cli", "bench", "--quick", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert "Warning" not in r.stderr, r.stderr  # no FutureWarning, DeprecationWarning, ... on a user's terminal
    data = json.loads((tmp_path / "results.json").read_text())
    assert data["meta"]["quick"] is True and "CPU cores" in data["meta"]["machine"]
    rows = pd.read_csv(tmp_path / "results.csv")
    assert set(rows.suite) == {"lights", "triangles", "moving", "resolution", "backends"}
    assert len(rows) == len(data["rows"])
    for col in ("ms_frame", "ms.initial", "ns_per_candidate", "rays_per_pixel", "raw_ray_ms", "total_over_raw"):
        assert rows[col].notna().all(), col
    assert list(rows[rows.suite == "lights"].x) == [10, 100]
    assert set(rows[rows.suite == "backends"].backend) == {"embree"}
    for name in ("lights", "triangles", "moving", "resolution", "backends"):
        assert (tmp_path / f"{name}.svg").read_text().lstrip().startswith("<?xml")
    md = (tmp_path / "bench.md").read_text()
    assert md.count("**") == 10 and "| emitters |" in md and "| bvh ms |" in md


def test_readme_section_is_replaced_not_appended(tmp_path):
    from pipeline.scaling.readme import replace_section

    readme = tmp_path / "README.md"
    readme.write_text("# Benchmarks\n\n## Other\n\nkept\n")
    replace_section("Mine", "one", readme)
    replace_section("Mine", "two", readme)
    text = readme.read_text()
    assert text.count("## Mine") == 1 and "two" in text and "one" not in text and "kept" in text


def test_bench_batch_suite_outputs(tmp_path):
    """The batch suite on a tiny spec: one row per backend with jobs a minute and the overhead
    share and their intervals over the interleaved repeats (values unchecked: a benchmark)."""
    from tiny_specs import tiny_cornell

    embree()
    spec = tmp_path / "tiny.toml"
    spec.write_text(tiny_cornell(seeds=(0, 1)))
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "pipeline.cli",
            "bench",
            "--suite",
            "batch",
            "--batch-spec",
            str(spec),
            "--backends",
            "embree",
            "--repeats",
            "2",
            "--out",
            str(tmp_path / "b"),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    rows = pd.read_csv(tmp_path / "b" / "results.csv")
    assert list(rows.suite) == ["batch"] and list(rows.backend) == ["embree"]
    row = rows.iloc[0]
    assert row.jobs == 5 and row.repeats == 2 and row.failed == 0  # a reference, 2 methods x 2 seeds
    assert row.wall_s_lo <= row.wall_s <= row.wall_s_hi and row.render_s > 0
    assert 0 < row.overhead_share < 1 and row.jobs_per_minute > 0
    # the overhead's split: run_batch's phases besides the renders, none of them empty here
    assert min(row.plan_s, row.recording_s, row.startup_s, row.score_s) > 0
    md = (tmp_path / "b" / "bench.md").read_text()
    assert "| jobs/minute |" in md and "| score s |" in md and "| renderer start-up and output s |" in md
