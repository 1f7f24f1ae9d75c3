"""Scale-out: `visreuse run --executor dask --scheduler ADDRESS` runs the same jobs on a real
Dask cluster (two worker processes on loopback) and gets the same job keys and the same pixels
as the local process pool, recorded in the store the same way."""

import pytest
from command_line import run_command
from distributed import LocalCluster
from tiny_specs import tiny_cornell

from pipeline.batch import manifest as manifest_mod
from pipeline.batch import spec as spec_mod
from pipeline.batch.run import run_batch
from pipeline.store import Store

TINY = tiny_cornell(seeds=(0, 1))


def _hashes(manifest_path):
    return {j["key"]: j["pixel_sha256"] for j in manifest_mod.load(manifest_path)["jobs"]}


def test_dask_cluster_gives_the_local_results(tmp_path, capsys):
    local = run_batch(spec_mod.loads(TINY), tmp_path / "local.sqlite", tmp_path / "local", progress=False)
    assert local.counts["ok"] == 5
    (tmp_path / "spec.toml").write_text(TINY)
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        code = run_command(
            "run",
            tmp_path / "spec.toml",
            "--store",
            tmp_path / "dask.sqlite",
            "--out",
            tmp_path / "dask",
            "--no-progress",
            "--executor",
            "dask",
            "--scheduler",
            cluster.scheduler_address,
        )
    assert code == 0
    with Store(tmp_path / "dask.sqlite") as st, Store(tmp_path / "local.sqlite") as sl:
        run = st.latest_run()
        dask_jobs, local_jobs = st.jobs(run), sl.jobs(local.run_id)
        assert sorted(dask_jobs.key) == sorted(local_jobs.key) and (dask_jobs.status == "ok").all()
        assert not dask_jobs.cached.any()
        # rendered by the workers into the shared (here: local) output folder
        assert dask_jobs.out.str.startswith(str(tmp_path / "dask")).all()
        wide = st.metrics_wide(run)
        assert wide[wide.method != "reference"].rmspe.notna().all()
        assert _hashes(st.run(run)["manifest"]) == _hashes(local.manifest)


def test_executor_arguments_are_checked(tmp_path, capsys):
    (tmp_path / "spec.toml").write_text(TINY)
    with pytest.raises(SystemExit) as e:
        run_command("run", tmp_path / "spec.toml", "--executor", "dask")
    assert e.value.code == 2 and "needs --scheduler" in capsys.readouterr().err
