"""The frames a batch's worker decodes to record or verify a job travel to the scoring
(Outcome.frames, pipeline/batch/frame_transfer.py) instead of being decoded again, and the
scoring keeps each job's last frame for the seed groups' bias/variance: the scores from them
equal the scores from the files, on real Embree renders of a tiny spec, whether the jobs were
rendered or reused; a shared block is gone once taken."""

import json
import os
import shutil
import subprocess
import sys
from multiprocessing import shared_memory
from pathlib import Path

import numpy as np
import pytest

from core.exr import read_exr
from pipeline.batch import evaluate, frame_transfer, job_files
from pipeline.batch import spec as spec_mod
from pipeline.batch.executor import LocalExecutor
from pipeline.batch.jobs import expand
from pipeline.batch.manifest import frame_hashes, pixel_hash
from pipeline.batch.run import run_batch
from pipeline.store import Store
from renderers.base import RenderResult

SPEC = """
scenes = ["colour_leak"]
backends = ["embree"]
methods = ["restir", "tokuyoshi2024"]
seeds = [0, 1]
frames = 3
resolution = [24, 16]
[reference]
spp = 16
"""


class FilesOnly(LocalExecutor):
    """The local executor with the carried frames dropped: the scoring reads every file."""

    def map(self, jobs):
        for o in super().map(jobs):
            assert o.status != "ok" or o.frames is not None  # the local executor carries them
            o.frames = None
            yield o


def _metrics(store_path, run_id) -> dict:
    with Store(store_path) as st:
        m = st.metrics(run_id, whole_job=False)
    return {(r.job_key, -1 if np.isnan(r.frame) else r.frame, r.name): r.value for r in m.itertuples()}


def _same(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(a[k] == b[k] or (np.isnan(a[k]) and np.isnan(b[k])) for k in a)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """One folder rendered (frames from recording), run again (from verification), and again
    with the frames dropped (from the files): each run's store."""
    out = tmp_path_factory.mktemp("frames")
    spec = spec_mod.loads(SPEC)
    stores = {}
    runs = [("rendered", None, None), ("reused", None, None), ("files", FilesOnly(progress=False), None)]
    runs.append(("files, last frames not kept", FilesOnly(progress=False), 1))
    for name, executor, last_frames_bytes in runs:
        stores[name] = out / f"{name}.sqlite"
        with pytest.MonkeyPatch.context() as mp:
            if last_frames_bytes is not None:  # the bias/variance reads the seeds' last frames again
                mp.setattr(evaluate, "LAST_FRAMES_BYTES", last_frames_bytes)
            summary = run_batch(spec, stores[name], out, progress=False, executor=executor)
        assert summary.counts["ok"] == 5 and not summary.problems, summary.problems
        assert summary.counts["cached"] == (0 if name == "rendered" else 5)
        stores[name] = (stores[name], summary.run_id)
    return out, spec, stores


def test_scores_from_carried_frames_equal_scores_from_files(runs):
    _, _, stores = runs
    files = _metrics(*stores["files"])
    assert any(name == "delta_e_itp" for _, _, name in files)  # colour leak was scored
    assert any(name == "rays_per_shaded_pixel" for _, _, name in files)  # so was aux.M
    assert any(name == "bv.bias" for _, _, name in files)  # and the seed groups' bias/variance
    assert _same(_metrics(*stores["rendered"]), files)
    assert _same(_metrics(*stores["reused"]), files)
    assert _same(_metrics(*stores["files, last frames not kept"]), files)


def test_verified_frames_are_the_files_pixels(runs):
    out, spec, _ = runs
    jobs, _ = expand(spec, out)
    p = next(j for j in jobs if j.job.method == "restir")
    problem, result, frames = job_files.verified(p.job.out, p.key)
    assert problem is None and result is not None and frames is not None
    on_disk = [read_exr(f) for f in RenderResult.load(p.job.out).frames]
    for a, b in zip(frames, on_disk, strict=True):
        assert np.array_equal(a.rgb, b.rgb) and a.aux.keys() == b.aux.keys()
    marker = json.loads((Path(p.job.out) / job_files.MARKER).read_text())
    assert marker["pixel_sha256"] == [pixel_hash(f.rgb) for f in frames] == frame_hashes(result.frames)
    # a damaged frame (same size: its pixel data flipped) gives no frames and the reason
    path = RenderResult.load(p.job.out).frames[0]
    data = bytearray(path.read_bytes())
    lo, hi = len(data) * 2 // 5, len(data) * 9 // 10
    data[lo:hi] = bytes(b ^ 0xFF for b in data[lo:hi])
    path.write_bytes(bytes(data))
    problem, _, frames = job_files.verified(p.job.out, p.key)
    assert problem and frames is None


def test_shared_frames_round_trip_and_are_unlinked(runs):
    out, spec, _ = runs
    jobs, _ = expand(spec, out)
    ref = next(j for j in jobs if j.is_reference)
    frames = [read_exr(f) for f in RenderResult.load(ref.job.out).frames]
    shared = frame_transfer.share(frames)
    assert shared is not None
    back = frame_transfer.take(shared)
    assert back is not None and len(back) == len(frames)
    for a, b in zip(back, frames, strict=True):
        assert np.array_equal(a.rgb, b.rgb) and a.rgb.dtype == b.rgb.dtype
        assert (a.var is None) == (b.var is None) and (a.var is None or np.array_equal(a.var, b.var))
        assert list(a.aux) == [k for k in b.aux if k in frame_transfer.SCORED_AUX]
        assert all(np.array_equal(a.aux[k], b.aux[k]) for k in a.aux)
    with pytest.raises(FileNotFoundError):
        shared_memory.SharedMemory(name=shared.name)
    assert frame_transfer.take(shared) is None  # taken once only: the scorer reads the files then


def _frames_of_one_job() -> list:
    from core.exr import Frame

    return [Frame(rgb=np.full((27, 48, 3), 0.5, np.float32), attributes={}) for _ in range(3)]


def test_a_full_dev_shm_hands_no_frames_over(monkeypatch):
    """No room for the block: share gives None (the scorer reads the files) and leaves no block
    behind, instead of the worker dying of SIGBUS on its first write into unbacked pages."""
    made: list[str] = []
    real = shared_memory.SharedMemory

    def recording(*args, **kwargs):
        block = real(*args, **kwargs)
        made.append(block.name)
        return block

    def full(fd, offset, length):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(frame_transfer.shared_memory, "SharedMemory", recording)
    monkeypatch.setattr(frame_transfer.os, "posix_fallocate", full)
    assert frame_transfer.share(_frames_of_one_job()) is None
    assert len(made) == 1
    with pytest.raises(FileNotFoundError):
        real(name=made[0])


@pytest.mark.skipif(
    os.geteuid() != 0 or shutil.which("unshare") is None, reason="needs root and unshare for a private /dev/shm"
)
def test_a_really_full_dev_shm_is_survived(tmp_path):
    """The same on a 64 KB /dev/shm of its own (a mount namespace): the process lives on."""
    script = tmp_path / "share.py"
    script.write_text(
        "import numpy as np\n"
        "from core.exr import Frame\n"
        "from pipeline.batch import frame_transfer\n"
        "f = [Frame(rgb=np.ones((180, 320, 3), np.float32), attributes={}) for _ in range(4)]\n"
        "print(frame_transfer.share(f))\n"
    )
    root = Path(__file__).resolve().parent.parent
    shell = f"mount -t tmpfs -o size=64k tmpfs /dev/shm && exec {sys.executable} {script}"
    p = subprocess.run(
        ["unshare", "-m", "sh", "-c", shell],
        cwd=root,
        env={**os.environ, "PYTHONPATH": str(root)},
        capture_output=True,
        text=True,
    )
    if p.returncode != 0 and "mount" in p.stderr:
        pytest.skip(f"no private tmpfs here: {p.stderr.strip()}")
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "None"
