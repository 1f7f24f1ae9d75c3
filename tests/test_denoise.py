"""The denoiser stage (pipeline/denoise/): OIDN's flags really set, its aux guides really used,
the content-addressed cache, the spec's [denoise] table and the batch's denoised.* metrics."""

from __future__ import annotations

import ctypes
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest
from render_helpers import frames, render
from tiny_specs import tiny_cornell

from core.exr import Frame, aux_images
from core.extras import not_installed
from pipeline.batch.run import run_batch
from pipeline.batch.spec import SpecError, load, loads
from pipeline.denoise import cache, oidn_filter
from pipeline.denoise.settings import DenoiseSettings
from pipeline.metrics.rmspe import rmspe
from pipeline.store import Store

ROOT = Path(__file__).resolve().parents[1]


def _noisy_frame(seed: int = 0, shape=(36, 64)) -> Frame:
    rng = np.random.default_rng(seed)
    rgb = (rng.random((*shape, 3)) * 4).astype(np.float32)
    albedo = np.full((*shape, 3), 0.5, np.float32)
    normal = np.zeros((*shape, 3), np.float32)
    normal[..., 2] = 1
    return Frame(rgb, aux=aux_images(albedo, normal))


def test_hdr_and_clean_aux_reach_the_filter():
    """The binding has no oidnSetFilter1b: hdr and cleanAux go through the bundled library's own
    symbol; read back with its oidnGetFilter1b, and an HDR output keeps values above 1."""
    f = _noisy_frame()
    out = oidn_filter.denoise(f.rgb, f.albedo, f.normal)
    st = oidn_filter._state()
    get = getattr(st["binding"][0], "__lib_oidn").oidnGetFilter1b
    get.argtypes, get.restype = [ctypes.c_void_p, ctypes.c_char_p], ctypes.c_bool
    guided = st["filters"][((36, 64), 3)]
    assert get(guided, b"hdr") and get(guided, b"cleanAux")
    assert out.max() > 1.5 and out.std() < f.rgb.std() / 4
    oidn_filter.denoise(f.rgb)
    assert not get(st["filters"][((36, 64), 1)], b"cleanAux")  # no guides: nothing to call clean


def test_bad_input_is_named():
    f = _noisy_frame()
    with pytest.raises(oidn_filter.DenoiserError, match="albedo and normal go together"):
        oidn_filter.denoise(f.rgb, f.albedo, None)
    bad = f.rgb.copy()
    bad[0, 0, 0] = np.nan
    with pytest.raises(oidn_filter.DenoiserError, match="color: has non-finite"):
        oidn_filter.denoise(bad)
    with pytest.raises(ValueError, match="no aux.albedo / aux.normal"):
        cache.denoised_frame(Frame(f.rgb), Path("/nonexistent"))


def test_albedo_and_normal_lower_rmspe_on_a_textured_scene(tmp_path):
    """shader_ball (textured): the guided denoise beats the colour-only one on every seed, and the
    paired mean difference lies beyond 3 standard errors of the seeds' spread. Fails where the
    aux images do not reach the filter (both the same) or carry no information."""
    res = (160, 90)
    ref = frames(render(tmp_path / "ref", "shader_ball", "reference", spp=256, resolution=res, seed=1000))[-1].rgb
    diffs = []
    for seed in range(6):
        f = frames(render(tmp_path / f"m{seed}", "shader_ball", "tokuyoshi2024", seed=seed, frames=4, resolution=res))
        last = f[-1]
        guided = rmspe(oidn_filter.denoise(last.rgb, last.albedo, last.normal), ref)
        colour_only = rmspe(oidn_filter.denoise(last.rgb), ref)
        assert guided < colour_only < rmspe(last.rgb, ref), (seed, guided, colour_only)
        diffs.append(guided - colour_only)
    d = np.array(diffs)
    assert d.mean() + 3 * d.std(ddof=1) / np.sqrt(len(d)) < 0, d


def test_cached_frame_is_reused_and_a_changed_frame_denoised_again(tmp_path):
    f = _noisy_frame(1)
    first = cache.denoised_frame(f, tmp_path)
    again = cache.denoised_frame(f, tmp_path)
    assert not first.cached and first.ms > 0
    assert again.cached and again.ms == 0 and again.path == first.path
    np.testing.assert_array_equal(again.rgb, first.rgb)
    changed = Frame(f.rgb.copy(), aux=dict(f.aux))
    changed.rgb[5, 7, 1] += 0.25  # one pixel of one channel
    third = cache.denoised_frame(changed, tmp_path)
    assert not third.cached and third.path != first.path
    albedo_changed = Frame(f.rgb, aux=aux_images(f.albedo * 0.9, f.normal))
    assert not cache.denoised_frame(albedo_changed, tmp_path).cached  # the guides are in the key
    assert len(list(tmp_path.glob("*.exr"))) == 3 and not list(tmp_path.glob(".*"))  # no temporary left


def test_a_damaged_cached_frame_is_denoised_again(tmp_path):
    f = _noisy_frame(2)
    first = cache.denoised_frame(f, tmp_path)
    first.path.write_bytes(b"not an exr")
    again = cache.denoised_frame(f, tmp_path)
    assert not again.cached
    np.testing.assert_array_equal(again.rgb, first.rgb)


def test_spec_table():
    assert loads("").denoise == DenoiseSettings()
    s = loads('[denoise]\nenabled = true\nframes = [0, -1]\nbackends = ["embree"]').denoise
    assert s.applies("embree") and not s.applies("vulkan") and s.chosen(4) == [0, 3]
    assert DenoiseSettings(True).chosen(4) == [3] and DenoiseSettings(True, "steady").chosen(4) == [1, 2, 3]
    for text, message in [
        ("[denoise]\nenabled = 1", "denoise.enabled must be true or false"),
        ('[denoise]\nframes = "first"', "denoise.frames = 'first'"),
        ('[denoise]\nbackends = "embree"', "denoise.backends: expected a list"),
        ("[denoise]\nstrength = 2", "denoise: unknown keys strength"),
    ]:
        with pytest.raises(SpecError, match=message):
            loads(text)


def test_default_batch_denoises_embree_and_the_extra_is_locked():
    d = load().denoise
    assert d.enabled and d.backends == ("embree",) and d.frames == "last"
    assert load(ROOT / "pipeline/batch/talk_scale_spec.toml").denoise.enabled
    assert not_installed("oidn") == "oidn not installed: pip install visreuse[denoise]"
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    assert extras["denoise"] == ["oidn==0.2.1"]
    assert "oidn==0.2.1 \\\n    --hash=sha256:" in (ROOT / "requirements.lock").read_text()


def test_batch_scores_denoised_frames_and_reuses_them(tmp_path):
    spec = loads(tiny_cornell(seeds=(0, 1)) + "\n[denoise]\nenabled = true\n")
    store = tmp_path / "s.sqlite"
    first = run_batch(spec, store, tmp_path, progress=False)
    assert not first.problems, first.problems
    with Store(store) as st:
        w = st.metrics_wide(first.run_id)
        m, ref = w[w.method != "reference"], w[w.method == "reference"]
        for name in ("denoised.rmspe", "denoised.rel_mean_error", "denoised.rmspe.R"):
            assert m[name].notna().all(), name
        assert m[m.seed == 0]["denoised.flip"].notna().all()  # FLIP where the raw frame gets it
        assert (m["denoised.frames"] == 1).all() and (m["denoised.cached"] == 0).all()
        assert ref.filter(like="denoised.").isna().all().all()  # the reference is never denoised
        # denoised RMSPE below raw on this noisy 24x16 image (each job's last frame)
        per_frame = st.metrics(first.run_id, whole_job=False)
        last = per_frame[(per_frame.frame == 1) & per_frame.name.isin(["rmspe", "denoised.rmspe"])]
        table = last.pivot_table(index="job_key", columns="name", values="value")
        assert (table["denoised.rmspe"] < table["rmspe"]).all()
    stored = sorted((tmp_path / "denoised").glob("*.exr"))
    assert len(stored) == 4
    contents = [p.read_bytes() for p in stored]
    second = run_batch(spec, store, tmp_path, progress=False)
    with Store(store) as st:
        assert st.jobs(second.run_id).cached.all()
        w = st.metrics_wide(second.run_id)
        m = w[w.method != "reference"]
        assert (m["denoised.cached"] == 1).all() and (m["denoised.ms"] == 0).all()
        previous = st.metrics_wide(first.run_id).set_index("job_key")["denoised.rmspe"].dropna()
        np.testing.assert_array_equal(m.set_index("job_key")["denoised.rmspe"].loc[previous.index], previous)
    again = sorted((tmp_path / "denoised").glob("*.exr"))
    assert again == stored and [p.read_bytes() for p in again] == contents  # read back, not written


def test_without_the_extra_the_run_says_how_to_install_it(tmp_path, monkeypatch):
    """oidn absent (an import that finds nothing): the run's problems name the extra (a note,
    not a failure of the run), and the raw scoring goes on (no denoised rows are attempted)."""
    from pipeline.batch.evaluate import Evaluator

    monkeypatch.setitem(__import__("sys").modules, "oidn", None)
    assert oidn_filter.available() == (False, "oidn not installed: pip install visreuse[denoise]")
    with Store(tmp_path / "s.sqlite") as st:
        ev = Evaluator(st, 1, denoise=DenoiseSettings(True))
        assert ev.denoise is None
        assert ev.notes == ["no frame denoised: oidn not installed: pip install visreuse[denoise]"] and not ev.errors
    summary = run_batch(
        loads(tiny_cornell() + "\n[denoise]\nenabled = true\n"), tmp_path / "b.sqlite", tmp_path, progress=False
    )
    assert summary.problems == ev.notes and not summary.write_failures
    with Store(tmp_path / "b.sqlite") as st:
        w = st.metrics_wide(summary.run_id)
        assert w[w.method != "reference"].rmspe.notna().all() and not w.filter(like="denoised.").size


def test_prune_removes_the_denoised_frames_no_kept_run_used(tmp_path):
    from pipeline.batch.prune import prune

    store, folder = tmp_path / "s.sqlite", tmp_path / "denoised"
    run_batch(loads(tiny_cornell(seeds=(0,)) + "\n[denoise]\nenabled = true\n"), store, tmp_path, progress=False)
    first = set(folder.glob("*.exr"))
    time.sleep(1.1)  # the store's run start has whole seconds: the second run starts after every write
    run_batch(loads(tiny_cornell(seeds=(1,)) + "\n[denoise]\nenabled = true\n"), store, tmp_path, progress=False)
    second = set(folder.glob("*.exr")) - first
    assert len(first) == len(second) == 2
    assert prune(store, tmp_path, keep_runs=2).denoised == 0 and set(folder.glob("*.exr")) == first | second
    dry = prune(store, tmp_path, keep_runs=1, dry_run=True)
    assert dry.denoised == 2 and dry.denoised_bytes > 0 and set(folder.glob("*.exr")) == first | second
    assert prune(store, tmp_path, keep_runs=1).denoised == 2
    assert set(folder.glob("*.exr")) == second
