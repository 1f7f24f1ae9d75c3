"""Batch: spec expansion, stable cache keys, skips, failures that do not stop the batch, resume
after a kill. Real renders on the Embree backend (tiny scenes); failures are real processes
failing: a wrapper in front of the real binary exits non-zero for one method, or kills the
batch worker that runs it."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from embree_wrapper import install

from pipeline.batch import spec as spec_mod
from pipeline.batch.jobs import expand, is_complete
from pipeline.batch.run import run_batch
from pipeline.store import Store

SPEC = """
scenes = ["cornell", "moving_occluder"]
backends = ["embree"]
methods = ["restir", "bitterli2020", "wyman2021"]
seeds = [0, 1]
frames = 4
resolution = [24, 16]
[reference]
spp = 64
[sweeps.fraction]
methods = ["wyman2021"]
rays = ["fraction"]
spatial_fraction = [0.25, 0.5]
"""
JOBS = 2 + 2 * 10  # per scene: a reference; restir 2 seeds, bitterli 2, wyman (1 + 2 sweep points) x 2


@pytest.fixture
def wrapped_embree(tmp_path, monkeypatch):
    """`make(fail=..., crash=..., sleep=...)`: the embree plugin runs a wrapper of the real binary."""
    return lambda **kw: install(tmp_path, monkeypatch, **kw)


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
    assert len(sets) == 6 and {(p["m_init"], p["spatial_k"]) for p in sets} == {
        (a, b) for a in (4, 8) for b in (1, 2, 3)
    }


def test_expansion_and_stable_keys(tmp_path):
    s = spec_mod.loads(SPEC)
    jobs, problems = expand(s, tmp_path)
    assert not problems
    refs = [j for j in jobs if j.is_reference]
    assert len(refs) == 2 and jobs[:2] == refs  # one per scene x backend, first
    assert len(jobs) == JOBS
    assert all(j.reference_key == refs[0].key for j in jobs[2:] if j.scene.name == "cornell")
    # A static scene's reference is one frame (the same integral every frame); an animated one's is not.
    assert {r.scene.name: r.job.frames for r in refs} == {"cornell": 1, "moving_occluder": 4}
    keys = [j.key for j in jobs]
    assert len(set(keys)) == len(keys)
    again, _ = expand(spec_mod.loads(SPEC), tmp_path)
    assert [j.key for j in again] == keys  # stable
    assert all(Path(j.job.out).name == j.key[:16] for j in jobs)
    # reference spp is part of the reference key only
    more_spp, _ = expand(spec_mod.loads(SPEC.replace("spp = 64", "spp = 128")), tmp_path)
    assert more_spp[0].key != keys[0] and [j.key for j in more_spp[2:]] == keys[2:]


def test_skips_are_reasons_not_failures(tmp_path, monkeypatch):
    from renderers.vulkan.plugin import VulkanRenderer

    s = spec_mod.loads(
        SPEC.replace('scenes = ["cornell", "moving_occluder"]', 'scenes = ["vpl_room"]').replace(
            'backends = ["embree"]', 'backends = ["embree", "vulkan", "nosuch"]'
        )
    )
    jobs, _ = expand(s, tmp_path)
    assert all("unknown backend" in j.skip for j in jobs if j.job.backend == "nosuch")
    # Every backend here renders VPLs (the Vulkan one too, shaders/vpl.comp)...
    assert not any(j.skip for j in jobs if j.job.backend in ("embree", "vulkan"))
    # ...a backend without a scene's feature skips it, with the reason.
    monkeypatch.setattr(VulkanRenderer, "features", VulkanRenderer.features - {"vpl"})
    jobs, _ = expand(s, tmp_path)
    assert all("vpl" in j.skip for j in jobs if j.job.backend == "vulkan")
    assert not any(j.skip for j in jobs if j.job.backend == "embree")


def test_failing_job_does_not_stop_the_batch(tmp_path, wrapped_embree):
    wrapped_embree(fail="bitterli2020")
    s = spec_mod.loads(SPEC)
    summary = run_batch(s, tmp_path / "s.sqlite", tmp_path, progress=False)
    assert summary.counts["failed"] == 4 and summary.counts["ok"] == JOBS - 4
    with Store(tmp_path / "s.sqlite") as st:
        jobs = st.jobs(summary.run_id)
        failed = jobs[jobs.status == "failed"]
        failed_keys = set(failed.key)
        assert len(jobs) == JOBS and set(failed.method) == {"bitterli2020"}
        assert failed.reason.str.contains("injected failure").all()
        wide = st.metrics_wide(summary.run_id)
        methods = wide[wide.method != "reference"]
        assert len(methods) == JOBS - 2 - 4
        assert (methods.rmspe > 0).all() and methods.rmspe.notna().all()
        assert methods.ms_frame.notna().all()
        # HDR-FLIP on one job a group, the lowest seed's (run.flip_jobs)
        lowest = methods.seed == methods.seed.min()
        assert methods[lowest].flip.notna().all() and methods[~lowest].flip.isna().all()
        moving = methods[methods.scene == "moving_occluder"]
        assert moving.temporal_delay.notna().all() and (moving.temporal_delay >= 0).all()
        assert methods["bv.bias"].notna().sum() == 2 * 4  # one per seed group
        t = st.timings(summary.run_id)
        assert set(t[t["pass"] == "initial"].job_key) >= set(methods.job_key)
        assert st.phases(summary.run_id) == pytest.approx(summary.phases)
    assert_phases_add_up(summary, rendered=t)
    # the rerun renders only what failed
    wrapped_embree()
    again = run_batch(s, tmp_path / "s.sqlite", tmp_path, progress=False)
    assert again.counts["cached"] == JOBS - 4 and again.counts["ok"] == JOBS
    with Store(tmp_path / "s.sqlite") as st:
        timings = st.timings(again.run_id)
    assert_phases_add_up(again, rendered=timings[timings.job_key.isin(failed_keys)])


def assert_phases_add_up(summary, rendered):
    """Where the batch's time went (pipeline/batch/phases.py): the phases add up to its wall time,
    the render split to the render phase, and `in the renderer` is the frame timings of the jobs
    it rendered (`rendered`: their timings rows), not of those it reused."""
    import json

    from pipeline.batch.phases import ORDER, RENDER_SPLIT

    phases = summary.phases
    top = sum(phases.get(name, 0.0) for name in ORDER)
    assert top == pytest.approx(phases["total"], rel=0.05, abs=0.5)  # what is outside a timer: bits
    assert sum(phases[p] for p in RENDER_SPLIT) == pytest.approx(phases["render"], rel=1e-6)  # one worker
    frames = rendered[rendered["pass"] == "total"]
    assert phases["in the renderer"] == pytest.approx(frames.ms.sum() / 1000, rel=1e-6, abs=1e-9)
    manifest = json.loads(summary.manifest.read_text())
    assert manifest["phases"] == pytest.approx(phases)


def test_crashing_worker_fails_its_job_only(tmp_path, wrapped_embree):
    wrapped_embree(crash="restir")
    s = spec_mod.loads(SPEC.replace('scenes = ["cornell", "moving_occluder"]', 'scenes = ["cornell"]'))
    summary = run_batch(s, tmp_path / "s.sqlite", tmp_path, progress=False)
    with Store(tmp_path / "s.sqlite") as st:
        jobs = st.jobs(summary.run_id)
    assert set(jobs[jobs.status == "failed"].method) == {"restir"}
    assert (jobs[jobs.method != "restir"].status == "ok").all()
    assert jobs[jobs.status == "failed"].reason.str.contains("worker process died").all()


def test_bad_scene_is_a_problem_not_a_crash(tmp_path):
    broken = tmp_path / "broken.usda"
    broken.write_text('#usda 1.0\ndef Mesh "Broken" {\n  point3f[] points = [(0, 0, 0), (1, 0\n')
    s = spec_mod.loads(SPEC.replace('["cornell", "moving_occluder"]', f'["cornell", "{broken}"]'))
    summary = run_batch(s, tmp_path / "s.sqlite", tmp_path, progress=False)
    assert summary.counts["ok"] == JOBS // 2 and any("broken" in p for p in summary.problems)
    with Store(tmp_path / "s.sqlite") as st:
        assert any("broken" in p for p in st.problems(summary.run_id))


def test_resume_after_kill(tmp_path, wrapped_embree):
    wrapped_embree(sleep=0.15)
    spec_file = tmp_path / "spec.toml"
    spec_file.write_text(SPEC)
    cli = Path(sys.executable).with_name("visreuse")
    proc = subprocess.Popen(
        [
            str(cli),
            "run",
            str(spec_file),
            "--store",
            str(tmp_path / "s.sqlite"),
            "--out",
            str(tmp_path),
            "--no-progress",
        ],
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.time() + 120

    def done():
        return len(list(tmp_path.glob("jobs/*/job.json")))

    while done() < 4 and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)  # the batch, its worker and the render
    proc.wait()
    finished = done()
    assert 4 <= finished < JOBS
    with Store(tmp_path / "s.sqlite") as st:
        killed = st.latest_run()
        assert st.run(killed)["finished"] is None
        assert (st.jobs(killed).status == "ok").sum() >= finished - 1  # recorded as they finished
    wrapped_embree()
    summary = run_batch(spec_mod.loads(SPEC), tmp_path / "s.sqlite", tmp_path, progress=False)
    assert summary.counts["ok"] == JOBS and summary.counts["cached"] >= finished
    jobs, _ = expand(spec_mod.loads(SPEC), tmp_path)
    assert all(is_complete(j.job.out, j.key) for j in jobs)


def test_seed_offset_moves_every_method_seed_and_keeps_the_reference(tmp_path):
    """`visreuse run --seed-offset N`: the replicate batch of docs/usage.md's verdicts section."""
    s = spec_mod.load().with_seed_offset(100)
    d = spec_mod.load()
    assert s.seeds == [x + 100 for x in d.seeds] and s.sequential_seeds == [x + 100 for x in d.sequential_seeds]
    assert all(s.seeds_for(b) == [x + 100 for x in d.seeds_for(b)] for b in ("embree", "vulkan", "mitsuba"))
    assert s.reference_seed == d.reference_seed and s.with_seed_offset(0) is s
    spec = tmp_path / "one.toml"
    spec.write_text('scenes = ["cornell"]\nbackends = ["embree"]\nmethods = ["restir"]\nseeds = [0, 1]\n')
    p = subprocess.run(
        [sys.executable, "-m", "pipeline.cli", "run", str(spec), "--seed-offset", "-1", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 2 and "--seed-offset -1" in p.stderr and "negative" in p.stderr


def test_reference_spp_by_backend():
    """[reference] spp_by_backend: a slower backend's reference at fewer samples (its variance is
    still in its var channels); a bad entry is a named spec error."""
    s = spec_mod.loads("[reference]\nspp = 1024\nspp_by_backend = { vulkan = 256 }\n")
    assert s.reference_spp_for("vulkan") == 256 and s.reference_spp_for("embree") == 1024
    with pytest.raises(spec_mod.SpecError, match="spp_by_backend"):
        spec_mod.loads("[reference]\nspp_by_backend = { vulkan = 0 }\n")
    with pytest.raises(spec_mod.SpecError, match="reference: unknown keys sp"):
        spec_mod.loads("[reference]\nsp = 3\n")


def test_nothing_renders_while_a_native_job_is_recorded(tmp_path, monkeypatch):
    """The worker records a finished job (every frame decoded and hashed) while the binary waits
    for its go-ahead (--paced), not while it renders the next job beside the recording: that
    shared the cores with frames whose times the batch reports. One job at a time also keeps what
    a kill loses to the job in flight. The real Embree binary, a list of four jobs."""
    from pipeline.batch import executor, job_files
    from renderers import registry

    jobs, _ = expand(spec_mod.loads(SPEC.replace('"cornell", "moving_occluder"', '"cornell"')), tmp_path)
    chunk = [p for p in jobs if not p.is_reference][:4]
    staged_renders_when_recording: list[int] = []
    record = job_files.record

    def counting_record(folder, key):
        time.sleep(0.5)  # a binary that did not wait would have rendered the next job by now
        staged = Path(folder).parent.glob(f"{job_files.STAGING}*")
        staged_renders_when_recording.append(sum((s / "render.json").is_file() for s in staged))
        return record(folder, key)

    monkeypatch.setattr(job_files, "record", counting_record)
    outcomes = executor.run_chunk(chunk, registry.get)
    assert [o.status for o in outcomes] == ["ok"] * 4
    assert staged_renders_when_recording == [1, 1, 1, 1]  # only the job being recorded
    assert all(is_complete(p.job.out, p.key) for p in chunk)
