"""Reproducibility: every run writes a manifest (inputs, versions, per-job pixel hashes);
`visreuse reproduce` renders its jobs again into a fresh folder and says per job whether the
images match. Real Embree renders of a tiny spec; the changed renders come from a real wrapper
process in front of the binary (tests/embree_wrapper.py)."""

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
from command_line import run_command
from embree_wrapper import install
from tiny_specs import tiny_cornell

from core.exr import Frame, read_exr
from pipeline.batch import manifest as manifest_mod
from pipeline.batch import spec as spec_mod
from pipeline.batch.reproduce import frames_agree, reproduce
from pipeline.batch.run import run_batch
from pipeline.store import Store

# A converged reference (1024 spp): its reseeded render is shown within 1% of the manifest's.
TINY = tiny_cornell(seeds=(0,)).replace("spp = 16", "spp = 1024")


@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    root = tmp_path_factory.mktemp("run")
    summary = run_batch(spec_mod.loads(TINY, "tiny.toml"), root / "s.sqlite", root, progress=False)
    assert summary.counts["ok"] == 3 and summary.manifest
    return root, summary


def test_manifest_records_inputs_versions_and_pixel_hashes(batch):
    root, summary = batch
    m = manifest_mod.load(summary.manifest)
    assert summary.manifest == root / "reports" / f"run-{summary.run_id}" / "manifest.json"
    with Store(root / "s.sqlite") as st:
        assert st.run(summary.run_id)["manifest"] == str(summary.manifest)
    scene = m["scenes"]["cornell"]
    assert scene["usda_sha256"] == hashlib.sha256(Path(scene["path"]).read_bytes()).hexdigest()
    assert len(scene["scene_hash"]) >= 16
    assert m["spec"]["raw"]["methods"] == ["restir", "bitterli2020"]
    assert m["spec"]["resolved"]["resolution"] == [24, 16] and m["seeds"] == {"methods": [0], "reference": 1000}
    assert m["git_revision"] and m["host"] and "numpy" in m["package_versions"]
    assert "embree" in m["backend_versions"]
    assert [j["method"] for j in m["jobs"]] == ["reference", "restir", "bitterli2020"]
    for j in m["jobs"]:
        assert {"key", "scene", "backend", "method", "params", "seed", "frames", "spp", "resolution"} <= set(j)
        files = [Path(j["out"]) / f for f in j["frame_files"]]
        assert len(files) == j["frames"] == len(j["pixel_sha256"])
        # the hash is of the float32 RGB pixels, not of the file (its header carries metadata)
        assert j["pixel_sha256"] == [manifest_mod.pixel_hash(read_exr(f).rgb) for f in files]
        assert j["pixel_sha256"][0] != hashlib.sha256(files[0].read_bytes()).hexdigest()


def test_reproduce_is_bitwise_here_and_warns_on_another_environment(batch, tmp_path):
    root, summary = batch
    m = json.loads(summary.manifest.read_text())
    m["host"] = "elsewhere x86_64 Linux 1.0"
    m["backend_versions"]["embree"] = "0.0.1 (older)"
    moved = tmp_path / "manifest.json"
    moved.write_text(json.dumps(m))
    result = reproduce(moved, tmp_path / "again")
    assert result.ok and [c.verdict for c in result.checks] == ["bitwise"] * 3
    assert any("host differs" in w for w in result.warnings)
    assert any("backend embree version differs" in w for w in result.warnings)
    assert not any("git revision" in w for w in result.warnings)
    # fresh renders, not the run's cache
    assert all((tmp_path / "again" / "jobs" / j["key"][:16] / "frame_0000.exr").is_file() for j in m["jobs"])
    assert json.loads((tmp_path / "again" / "reproduce.json").read_text())["ok"] is True


def test_reproduce_tells_statistical_from_differs(batch, tmp_path, monkeypatch, capsys):
    root, summary = batch
    # The reference renders with another seed (same integral, other noise: the Z-test with the
    # references' variance passes); restir comes out 1.5x brighter (differs); bitterli unchanged.
    install(tmp_path, monkeypatch, reseed="reference", scale="restir", factor=1.5)
    code = run_command("reproduce", summary.manifest, "--out", tmp_path / "again")
    out = capsys.readouterr().out
    assert code == 1
    verdicts = {line.split()[3]: line.split()[5] for line in out.splitlines()[1:]}
    assert verdicts == {"reference": "statistical", "restir": "differs", "bitterli2020": "bitwise"}
    assert "mean rel. diff" in out


def _frames(shape, sigma, shift=0.0, seed=0, var=False):
    """Two renders of a smooth signal (so blocks differ in signal, not in expectation) with
    independent noise of sd sigma (relative to the mean) per pixel; the second shifted by `shift`."""
    rng = np.random.default_rng(seed)
    h, w = shape
    signal = (0.5 + np.outer(np.linspace(0, 1, h), np.linspace(0, 1, w)))[..., None].repeat(3, -1)

    def noise():
        return rng.normal(0, sigma * signal.mean(), signal.shape)

    v = np.full(signal.shape, (sigma * signal.mean()) ** 2, np.float32) if var else None
    return (
        Frame((signal + noise()).astype(np.float32), v),
        Frame(((signal + noise()) * (1 + shift)).astype(np.float32), v),
    )


def test_agreement_is_shown_by_the_images_variance_not_a_tolerance():
    """Closed form: at 96x64 with per-pixel noise sd 2% of the mean the difference of two means
    has se 2% * sqrt(2 / 6144) ~ 0.036% (from the 96 8x8 blocks of the difference image), so
    "within +-1%" is shown, and a 4% regression (which a 5% tolerance passed) is a significant
    difference. At 24x16 with noise sd 100% (se ~ 7%) neither can be shown: undecided, not a
    pass. References use their var channels."""
    assert frames_agree(*_frames((64, 96), 0.02))[0] == "statistical"
    verdict, why = frames_agree(*_frames((64, 96), 0.02, shift=0.04))
    assert verdict == "differs" and "+4.0 pp" in why
    verdict, why = frames_agree(*_frames((16, 24), 1.0))
    assert verdict == "undecided" and "detectable" in why
    assert frames_agree(*_frames((16, 24), 1.0, shift=0.04))[0] == "undecided"
    assert frames_agree(*_frames((64, 96), 0.1, var=True))[0] == "statistical"
    assert frames_agree(*_frames((64, 96), 0.1, shift=0.04, var=True))[0] == "differs"
    a, b = _frames((16, 24), 0.02)
    assert frames_agree(a, Frame(b.rgb[:8]))[0] == "differs"
