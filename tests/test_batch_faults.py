"""Faults of the batch's results folder, on real Embree renders of a tiny spec: a damaged cached
frame is rendered again (not trusted), two runs on one folder do not clear each other's jobs
(the second waits for the first's lock, or refuses with --no-wait naming the holder), and a
render that cannot write its files (RLIMIT_FSIZE on the real binary: a full disk) leaves no job
counted done, while a rerun completes it."""

import json
import os
import signal
import stat
import subprocess
import sys
from pathlib import Path

import pytest
from embree_wrapper import install
from render_helpers import embree
from tiny_specs import tiny_cornell

from pipeline.batch import spec as spec_mod
from pipeline.batch.job_files import verify
from pipeline.batch.jobs import expand, is_complete
from pipeline.batch.lock import results_lock
from pipeline.batch.run import run_batch
from pipeline.store import Store

SPEC = tiny_cornell(seeds=(0,))
JOBS = 3  # a reference, restir, bitterli2020


def visreuse_run(spec_file: Path, out: Path, *extra) -> subprocess.Popen:
    cli = Path(sys.executable).with_name("visreuse")
    return subprocess.Popen(
        [str(cli), "run", str(spec_file), "--store", str(out / "s.sqlite"), "--out", str(out), "--no-progress", *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def test_damaged_cached_frame_is_rendered_again(tmp_path):
    spec = spec_mod.loads(SPEC)
    first = run_batch(spec, tmp_path / "s.sqlite", tmp_path, progress=False)
    assert first.counts["ok"] == JOBS and not first.write_failures
    jobs, _ = expand(spec, tmp_path)
    damaged = next(p for p in jobs if p.job.method == "restir")
    frame = Path(damaged.job.out) / "frame_0001.exr"
    frame.write_bytes(frame.read_bytes()[: frame.stat().st_size // 2])  # a torn write
    assert not is_complete(damaged.job.out, damaged.key)
    again = run_batch(spec, tmp_path / "s.sqlite", tmp_path, progress=False)
    assert again.counts == {"ok": JOBS, "failed": 0, "skipped": 0, "cached": JOBS - 1}
    assert not again.problems and again.manifest
    with Store(tmp_path / "s.sqlite") as st:
        rows = st.jobs(again.run_id).set_index("key")
        assert not rows.loc[damaged.key, "cached"] and rows.cached.sum() == JOBS - 1
    assert is_complete(damaged.job.out, damaged.key)
    # Same-sized damage is caught by the hashes: flip bits inside the other frame. The frames are
    # uncompressed, so the file's last bytes are the last row's aux.vbar (channels in name order),
    # outside the RGB pixel hash: the aux hash finds it.
    other = Path(damaged.job.out) / "frame_0000.exr"
    data = bytearray(other.read_bytes())
    data[-64:-32] = bytes(b ^ 0xFF for b in data[-64:-32])
    other.write_bytes(bytes(data))
    assert not is_complete(damaged.job.out, damaged.key)
    assert "beside RGB" in verify(damaged.job.out, damaged.key)


def test_two_runs_at_once_on_one_folder(tmp_path, monkeypatch):
    install(tmp_path, monkeypatch, sleep=0.3)  # long enough that the two runs overlap
    spec_file = tmp_path / "spec.toml"
    spec_file.write_text(SPEC)
    out = tmp_path / "results"
    runs = [visreuse_run(spec_file, out), visreuse_run(spec_file, out)]
    results = [p.communicate(timeout=600) for p in runs]
    assert [p.returncode for p in runs] == [0, 0], [err for _, err in results]
    waited = [err for _, err in results if "waiting for results folder" in err]
    assert len(waited) == 1 and "pid " in waited[0]
    with Store(out / "s.sqlite") as st:
        runs_ok = [st.jobs(r) for r in (1, 2)]
    assert all(len(j) == JOBS and (j.status == "ok").all() for j in runs_ok)
    assert runs_ok[1].cached.all()  # the second found the first's jobs whole


def test_no_wait_refuses_naming_the_holder(tmp_path):
    spec_file = tmp_path / "spec.toml"
    spec_file.write_text(SPEC)
    with results_lock(tmp_path):
        p = visreuse_run(spec_file, tmp_path, "--no-wait")
        _, err = p.communicate(timeout=300)
    assert p.returncode == 1
    assert f"pid {os.getpid()}" in err and "in use by" in err
    assert not (tmp_path / "jobs").exists()


_LIMITED = """#!{python}
import os, resource, signal, sys
# Ignored: writes fail with EFBIG, as on a full disk; default: the kernel kills the writer (Python
# itself ignores SIGXFSZ, and an ignored signal stays ignored across exec, so set both ways).
signal.signal(signal.SIGXFSZ, signal.SIG_IGN if {ignore} else signal.SIG_DFL)
resource.setrlimit(resource.RLIMIT_FSIZE, ({limit}, {limit}))
os.execv({real!r}, [{real!r}, *sys.argv[1:]])
"""


@pytest.mark.parametrize("ignore_signal", [True, False], ids=["write-error", "killed-by-SIGXFSZ"])
def test_files_that_cannot_be_written_leave_no_job_done(tmp_path, monkeypatch, ignore_signal):
    limited = tmp_path / "visreuse-embree-limited"
    # 1 KiB a file: below every frame EXR and render.json of the tiny spec (~2-4 KiB each).
    limited.write_text(
        _LIMITED.format(python=sys.executable, ignore=ignore_signal, limit=1024, real=str(embree().built_binary()))
    )
    limited.chmod(limited.stat().st_mode | stat.S_IEXEC)
    monkeypatch.setenv("VISREUSE_EMBREE_BIN", str(limited))
    spec = spec_mod.loads(SPEC)
    full = run_batch(spec, tmp_path / "s.sqlite", tmp_path, progress=False)
    assert full.counts["failed"] == JOBS and full.counts["ok"] == 0
    with Store(tmp_path / "s.sqlite") as st:
        jobs = st.jobs(full.run_id)
    assert (jobs.status == "failed").all() and jobs.reason.str.len().gt(0).all()
    if not ignore_signal:
        assert jobs.reason.str.contains(f"signal {int(signal.SIGXFSZ)}").all()
    planned, _ = expand(spec, tmp_path)
    assert not any(Path(p.job.out).exists() for p in planned)  # nothing half-written in place
    assert not [p for p in (tmp_path / "jobs").iterdir()]  # nor left staged
    monkeypatch.delenv("VISREUSE_EMBREE_BIN")
    again = run_batch(spec, tmp_path / "s.sqlite", tmp_path, progress=False)
    assert again.counts["ok"] == JOBS and again.counts["cached"] == 0
    assert all(is_complete(p.job.out, p.key) for p in planned)
    assert all(json.loads((Path(p.job.out) / "job.json").read_text())["pixel_sha256"] for p in planned)


def test_manifest_and_report_not_written_is_a_failed_run(tmp_path):
    spec_file = tmp_path / "spec.toml"
    spec_file.write_text(SPEC)
    (tmp_path / "reports").write_text("a file where the reports folder should be")
    p = visreuse_run(spec_file, tmp_path)
    out, err = p.communicate(timeout=300)
    assert p.returncode == 1
    assert "manifest not written" in err and "report not written" in err
    assert "3 ok" in err and not out.strip()  # every job rendered; no report path printed
    with Store(tmp_path / "s.sqlite") as st:
        problems = st.problems(st.latest_run())
    assert any("manifest not written" in t for t in problems) and any("report not written" in t for t in problems)
