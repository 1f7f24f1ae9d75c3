"""Batch: spec expansion, stable cache keys, skips, failures that do not stop the batch,
resume after a kill. Uses the in-Python fake backend (tests/fake_backend.py)."""
import functools
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

import fake_backend
from pipeline.batch import spec as spec_mod
from pipeline.batch.jobs import expand, is_complete
from pipeline.batch.run import run_batch
from pipeline.store import Store

SPEC = """
scenes = ["still", "moving"]
backends = ["fake"]
methods = ["restir", "bitterli2020", "wyman2021"]
seeds = [0, 1]
frames = 4
resolution = [24, 16]
[reference]
spp = 16
[sweeps.fraction]
methods = ["wyman2021"]
rays = ["fraction"]
spatial_fraction = [0.25, 0.5]
"""


def fakes(**kw):
    return dict(get_renderer=functools.partial(fake_backend.get_renderer, **kw),
                all_renderers=functools.partial(fake_backend.all_renderers, **kw),
                scene_info=fake_backend.scene_info, scene_names=lambda: ["still", "moving"])


def test_default_spec_loads():
    s = spec_mod.load()
    assert s.scenes == "all" and s.backends == "available" and s.methods == "plan"
    assert len(s.seeds) >= 1 and s.resolution and s.frames
    # the rays sweep adds variants for the methods it names only
    assert len(s.param_sets("wyman2021")) == 1 + len(s.sweeps[0].points())
    assert len(s.param_sets("restir")) == 1


def test_spec_errors():
    with pytest.raises(spec_mod.SpecError, match="unknown keys"):
        spec_mod.loads("colour = 1")
    with pytest.raises(spec_mod.SpecError, match="unknown methods"):
        spec_mod.loads('methods = ["nope"]')
    with pytest.raises(spec_mod.SpecError, match="spatial_fraction"):
        spec_mod.loads("[sweep]\nspatial_fraction = [2.0]")


def test_cartesian_sweep():
    s = spec_mod.loads("[sweep]\nm_init = [4, 8]\nspatial_k = [1, 2, 3]")
    sets = s.param_sets("restir")
    assert len(sets) == 6 and {(p["m_init"], p["spatial_k"]) for p in sets} == {(a, b) for a in (4, 8) for b in (1, 2, 3)}


def test_expansion_and_stable_keys(tmp_path):
    s = spec_mod.loads(SPEC)
    jobs, problems = expand(s, tmp_path, **fakes())
    assert not problems
    refs = [j for j in jobs if j.is_reference]
    assert len(refs) == 2 and jobs[:2] == refs             # one per scene x backend, first
    # per scene: restir 2 seeds, bitterli 2, wyman (1 + 2 sweep points) x 2 = 10
    assert len(jobs) == 2 + 2 * 10
    assert all(j.reference_key == refs[0].key for j in jobs[2:] if j.scene.name == "still")
    keys = [j.key for j in jobs]
    assert len(set(keys)) == len(keys)
    again, _ = expand(spec_mod.loads(SPEC), tmp_path, **fakes())
    assert [j.key for j in again] == keys                  # stable
    assert all(Path(j.job.out).name == j.key[:16] for j in jobs)
    # reference spp is part of the reference key only
    more_spp, _ = expand(spec_mod.loads(SPEC.replace("spp = 16", "spp = 32")), tmp_path, **fakes())
    assert more_spp[0].key != keys[0] and [j.key for j in more_spp[2:]] == keys[2:]


def test_skips_are_reasons_not_failures(tmp_path):
    s = spec_mod.loads(SPEC.replace('["restir", "bitterli2020", "wyman2021"]', '["restir", "tokuyoshi2024-rgb"]')
                       .replace('backends = ["fake"]', 'backends = ["fake", "nosuch"]'))
    jobs, _ = expand(s, tmp_path, **fakes())
    rgb = [j for j in jobs if j.job.method == "tokuyoshi2024-rgb" and j.job.backend == "fake"]
    assert rgb and all("does not implement" in j.skip for j in rgb)
    assert all("unknown backend" in j.skip for j in jobs if j.job.backend == "nosuch")
    info = fake_backend.scene_info("still")
    info.features = ["rect", "vpl"]
    jobs, _ = expand(s, tmp_path, **{**fakes(), "scene_info": lambda n: info})
    assert all("lacks scene features: vpl" in j.skip for j in jobs
               if j.job.backend == "fake" and j.job.method != "tokuyoshi2024-rgb")


def test_failing_job_does_not_stop_the_batch(tmp_path):
    s = spec_mod.loads(SPEC)
    summary = run_batch(s, tmp_path / "s.sqlite", tmp_path, progress=False, **fakes(fail=("bitterli2020",)))
    assert summary.counts["failed"] == 4 and summary.counts["ok"] == 18
    with Store(tmp_path / "s.sqlite") as st:
        jobs = st.jobs(summary.run_id)
        failed = jobs[jobs.status == "failed"]
        assert len(jobs) == 22 and set(failed.method) == {"bitterli2020"}
        assert failed.reason.str.contains("simulated failure").all()
        wide = st.metrics_wide(summary.run_id)
        methods = wide[wide.method != "reference"]
        assert len(methods) == 16 and methods.rmspe.between(0.05, 0.5).all()
        assert methods.flip.notna().all() and methods.ms_frame.notna().all()
        moving = methods[methods.scene == "moving"]
        assert (moving.temporal_delay == 0).all()               # the fake's methods do not lag
        assert methods["bv.bias"].notna().sum() == 2 * 4        # one per seed group
        t = st.timings(summary.run_id)
        assert t[t["pass"] != "shade"].rays.notna().all() and t[t["pass"] == "shade"].rays.isna().all()
    # the rerun renders only what failed
    again = run_batch(s, tmp_path / "s.sqlite", tmp_path, progress=False, **fakes())
    assert again.counts["cached"] == 18 and again.counts["ok"] == 22


def test_crashing_worker_fails_its_job_only(tmp_path):
    s = spec_mod.loads(SPEC.replace('scenes = ["still", "moving"]', 'scenes = ["still"]'))
    summary = run_batch(s, tmp_path / "s.sqlite", tmp_path, progress=False, **fakes(crash=("restir",)))
    with Store(tmp_path / "s.sqlite") as st:
        jobs = st.jobs(summary.run_id)
    assert set(jobs[jobs.status == "failed"].method) == {"restir"}
    assert (jobs[jobs.method != "restir"].status == "ok").all()
    assert jobs[jobs.status == "failed"].reason.str.contains("worker process died").all()


def test_bad_scene_is_a_problem_not_a_crash(tmp_path):
    s = spec_mod.loads(SPEC.replace('["still", "moving"]', '["still", "broken"]'))
    summary = run_batch(s, tmp_path / "s.sqlite", tmp_path, progress=False, **fakes())
    assert summary.counts["ok"] == 11 and any("Broken.points" in p for p in summary.problems)
    with Store(tmp_path / "s.sqlite") as st:
        assert any("broken" in p for p in st.problems(summary.run_id))


def test_resume_after_kill(tmp_path):
    script = textwrap.dedent(f"""
        import functools, sys
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        import fake_backend
        from pipeline.batch import spec
        from pipeline.batch.run import run_batch
        kw = dict(sleep=0.15)
        run_batch(spec.loads({SPEC!r}), {str(tmp_path / 's.sqlite')!r}, {str(tmp_path)!r}, progress=False,
                  get_renderer=functools.partial(fake_backend.get_renderer, **kw),
                  all_renderers=functools.partial(fake_backend.all_renderers, **kw),
                  scene_info=fake_backend.scene_info)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], cwd=Path(__file__).parents[1],
                            start_new_session=True)
    deadline = time.time() + 60
    done = lambda: len(list(tmp_path.glob("jobs/*/job.json")))
    while done() < 4 and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)                       # the batch and its worker
    proc.wait()
    finished = done()
    assert 4 <= finished < 22
    with Store(tmp_path / "s.sqlite") as st:
        killed = st.latest_run()
        assert st.run(killed)["finished"] is None
        assert (st.jobs(killed).status == "ok").sum() >= finished - 1   # recorded as they finished
    summary = run_batch(spec_mod.loads(SPEC), tmp_path / "s.sqlite", tmp_path, progress=False, **fakes())
    assert summary.counts["ok"] == 22 and summary.counts["cached"] >= finished
    jobs, _ = expand(spec_mod.loads(SPEC), tmp_path, **fakes())
    assert all(is_complete(j.job.out, j.key) for j in jobs)
