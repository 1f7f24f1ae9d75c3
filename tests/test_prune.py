"""`visreuse prune` on real Embree renders of a tiny spec: the job folders no kept run refers to
go, the kept runs' stay (a rerun of the latest spec renders nothing), a removed job is rendered
again when a spec asks for it, the report of a pruned run still builds and says what is gone,
folders the store does not know are never touched, and bad requests are named."""

from pathlib import Path

from command_line import run_command
from render_helpers import embree
from tiny_specs import tiny_cornell

from pipeline.batch import spec as spec_mod
from pipeline.batch.lock import results_lock
from pipeline.batch.run import run_batch
from pipeline.store import Store
from reports.build import build_report


def two_runs(tmp_path: Path):
    """Run 1 (seed 0) and run 2 (seed 1) on one folder: run 2 reuses the reference only."""
    embree()
    store = tmp_path / "s.sqlite"
    first = run_batch(spec_mod.loads(tiny_cornell(seeds=(0,))), store, tmp_path, progress=False)
    second = run_batch(spec_mod.loads(tiny_cornell(seeds=(1,))), store, tmp_path, progress=False)
    assert first.counts["ok"] == 3 and second.counts == {"ok": 3, "failed": 0, "skipped": 0, "cached": 1}
    with Store(store) as st:
        outs = {r: {Path(o) for o in st.jobs(r).out} for r in (first.run_id, second.run_id)}
    return store, outs


def test_prune_keeps_the_latest_run_and_removes_the_rest(tmp_path):
    store, outs = two_runs(tmp_path)
    only_first = outs[1] - outs[2]
    assert len(only_first) == 2 and all(p.is_dir() for p in only_first)
    stranger = tmp_path / "jobs" / "not-a-job-of-this-store"  # another store's or a user's folder
    stranger.mkdir()
    (stranger / "keep.txt").write_text("mine")

    assert run_command("prune", "--store", store, "--out", tmp_path, "--dry-run") == 0
    assert all(p.is_dir() for p in outs[1] | outs[2])  # a dry run removes nothing

    assert run_command("prune", "--store", store, "--out", tmp_path) == 0
    assert not any(p.exists() for p in only_first)
    assert all(p.is_dir() for p in outs[2])
    assert (stranger / "keep.txt").read_text() == "mine"

    # The latest spec again: every job still there, nothing rendered.
    again = run_batch(spec_mod.loads(tiny_cornell(seeds=(1,))), store, tmp_path, progress=False)
    assert again.counts["cached"] == 3
    # The pruned run's report still builds, and says its frames are gone instead of failing.
    index = Path(build_report(store, 1, tmp_path / "report-1"))
    assert "not on disk any more" in index.read_text()
    # The pruned spec again: its removed jobs are rendered again, the reference reused.
    back = run_batch(spec_mod.loads(tiny_cornell(seeds=(0,))), store, tmp_path, progress=False)
    assert back.counts == {"ok": 3, "failed": 0, "skipped": 0, "cached": 1}
    assert all((p / "render.json").is_file() for p in only_first)


def test_keep_runs_two_removes_nothing_of_either(tmp_path):
    store, outs = two_runs(tmp_path)
    assert run_command("prune", "--store", store, "--out", tmp_path, "--keep-runs", "2") == 0
    assert all(p.is_dir() for p in outs[1] | outs[2])


def test_bad_requests_are_named(tmp_path, capsys):
    assert run_command("prune", "--store", tmp_path / "none.sqlite", "--out", tmp_path) == 2
    assert "no results store at" in capsys.readouterr().err
    store, _ = two_runs(tmp_path)
    assert run_command("prune", "--store", store, "--out", tmp_path, "--keep-runs", "0") == 2
    assert "--keep-runs 0: expected an integer >= 1" in capsys.readouterr().err
    with results_lock(tmp_path):  # a run holds the folder: prune refuses, naming it
        assert run_command("prune", "--store", store, "--out", tmp_path) == 1
    assert "in use by pid" in capsys.readouterr().err
