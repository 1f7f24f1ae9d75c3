"""The Vulkan compute backend (renderers/vulkan) on whatever Vulkan device the machine has
(lavapipe in CI): its command-line contract, and agreement with the Embree backend.

Both binaries draw the same random numbers for the same seed (pcg4d, same streams), so the
same seed gives the same decisions wherever the same visibility is found; float differences
(GLSL vs C++ maths, the BVH's triangle test vs Embree's) only flip ties such as a camera ray
through the corner where two meshes meet. Statistical agreement is tested with disjoint seeds.
Small resolution, few seeds: lavapipe runs on the CPU."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest
from render_helpers import CONTRACT_JOB, embree, flags, native_run, require
from scipy import stats

from core import interchange
from core.exr import read_exr
from core.rec709 import REC709, luminance
from pipeline.analysis.significance import one_sample
from pipeline.cli import main
from pipeline.metrics.ztest import block_ztest
from pipeline.scenes_index import resolve
from pipeline.usd.loader import load_scene

RES = (64, 48)
METHODS = ["restir", "bitterli2020", "wyman2021", "tokuyoshi2024", "tokuyoshi2024+bitterli2020", "tokuyoshi2024-rgb"]
LUM = REC709


def vulkan():
    return require("vulkan")  # built by the set-up; lavapipe is its device without a GPU


@pytest.fixture(scope="module")
def scenes(interchange_folder):
    def get_scene(name, res=RES):
        return interchange_folder(name, res)

    return get_scene


@pytest.fixture(scope="module")
def run(render_cache, scenes):
    """(backend, scene, method, seed, frames, spp, extra, res) -> (render.json, frames), cached."""

    def go(backend, scene, method, seed=0, frames=3, spp=64, extra=(), res=RES):
        def make(out):
            exe = vulkan().binary() if backend == "vulkan" else embree().binary()
            out.mkdir()
            return native_run(exe, scenes(scene, res), method, out, *extra, seed=seed, frames=frames, spp=spp)

        key = ("binary", backend, scene, method, seed, frames, spp, tuple(extra), res)
        return render_cache.get(key, make)

    return go


def test_render_through_the_cli_writes_the_contract(tmp_path, capsys):
    out = tmp_path / "o"
    code = main(["render", "moving_occluder", *flags(backend="vulkan", out=out, **CONTRACT_JOB)])
    assert code == 0, capsys.readouterr().err
    record = json.loads((out / "render.json").read_text())
    assert record["backend"] == "vulkan" and record["method"] == "tokuyoshi2024" and record["seed"] == 4
    assert record["traversal"] in ("bvh-compute", "ray-query")
    assert record["device"] and record["driver"]["name"] and record["backend_version"]
    assert record["params"]["m_init"] == 4 and record["resolution"] == [64, 48]
    assert record["frame_files"] == ["frame_0000.exr", "frame_0001.exr", "frame_0002.exr"]
    for t in record["timings"]:
        assert {"gbuffer", "initial", "temporal", "spatial", "shade", "total"} <= set(t["ms"])
        assert all(v >= 0 for v in t["ms"].values())
        assert set(t["rays"]) == {"initial", "spatial", "final"}
        assert t["rays_per_pixel"] == pytest.approx(t["shadow_rays"] / (64 * 48))
    frame = read_exr(out / "frame_0002.exr")
    assert frame.rgb.shape == (48, 64, 3) and np.isfinite(frame.rgb).all()
    assert frame.attributes["backend"] == "vulkan" and frame.attributes["method"] == "tokuyoshi2024"
    assert {"vbar", "W", "M"} <= set(frame.aux)


def test_exit_codes_of_the_binary(tmp_path, scenes):
    exe = str(vulkan().binary())
    cornell = str(scenes("cornell"))
    p = subprocess.run(
        [exe, "--scene", cornell, "--method", "restir", "--out", str(tmp_path), "--set", "max_age=-1"],
        capture_output=True,
        text=True,
    )
    assert p.returncode == 2 and "max_age" in p.stderr
    p = subprocess.run(
        [exe, "--scene", cornell, "--method", "nope", "--out", str(tmp_path)], capture_output=True, text=True
    )
    assert p.returncode == 2 and "nope" in p.stderr
    bad = tmp_path / "bad"
    interchange.write(load_scene(resolve("cornell"), resolution=RES), bad)
    header = json.loads((bad / "scene.json").read_text())
    header["version"] = 99
    (bad / "scene.json").write_text(json.dumps(header))
    p = subprocess.run(
        [exe, "--scene", str(bad), "--method", "restir", "--out", str(tmp_path)], capture_output=True, text=True
    )
    assert p.returncode == 3 and "version" in p.stderr
    assert "vpl" in vulkan().features  # instant radiosity (vpl.comp)
    p = subprocess.run(
        [exe, "--scene", cornell, "--method", "restir", "--out", str(tmp_path), "--device", "no-such-gpu"],
        capture_output=True,
        text=True,
    )
    assert p.returncode == 4 and "no-such-gpu" in p.stderr


def test_availability_needs_a_vulkan_device(tmp_path, monkeypatch):
    from renderers.vulkan.plugin import VulkanRenderer

    fake = tmp_path / "visreuse-vulkan"
    fake.write_text(
        "#!/bin/sh\n[ \"$1\" = --version ] && { echo 0.0-fake; exit 0; }\necho 'no Vulkan device' >&2; exit 4\n"
    )
    fake.chmod(0o755)
    monkeypatch.setenv("VISREUSE_VULKAN_BIN", str(fake))
    ok, why = VulkanRenderer().availability()
    assert not ok and "no Vulkan device" in why
    monkeypatch.setenv("VISREUSE_VULKAN_BIN", str(tmp_path / "missing"))
    ok, why = VulkanRenderer().availability()
    assert not ok and "missing" in why


@pytest.mark.parametrize("scene", ["petit_coin", "moving_occluder", "colour_leak", "cornell"])
def test_same_seed_same_rays_and_image_as_embree(run, scene):
    """Same random numbers + same visibility = same decisions: the ray counts of every pass and
    frame are equal, the images equal to float precision. Exception (documented in
    renderers/vulkan/README.md): a camera ray through the corner where two meshes meet may hit
    the other mesh (cornell: 5 of 3072 pixels); that may change a few rays, so counts there are
    allowed to differ by 0.5% and images by 0.5% of the pixels."""
    for method in METHODS:
        rv, iv = run("vulkan", scene, method, seed=3)
        re, ie = run("embree", scene, method, seed=3)
        for tv, te in zip(rv["timings"], re["timings"]):
            for k in ("initial", "spatial", "final"):
                assert abs(tv["rays"][k] - te["rays"][k]) <= 0.005 * max(te["rays"][k], 1), (
                    method,
                    tv["rays"],
                    te["rays"],
                )
            if scene != "cornell":
                assert tv["rays"] == te["rays"], (method, tv["frame"])
        for a, b in zip(iv, ie):
            close = np.isclose(a.rgb, b.rgb, rtol=1e-4, atol=1e-6 * b.rgb.max()).all(axis=2)
            assert close.mean() >= (1.0 if scene != "cornell" else 0.995), (method, 1 - close.mean())


@pytest.mark.parametrize("scene", ["petit_coin", "colour_leak"])
def test_reference_matches_the_embree_reference(run, scene):
    """Independent seeds: the means agree within 2% (an equivalence bound) and per 8x8 block within both variances.
    Pixels whose camera ray ties between two meshes (found as the pixels where the same-seed
    references disagree) are left out, and must be under 0.5% of the image. 1024 spp: past
    llvmpipe's loop limiter, so the chunked reference dispatches are exercised."""
    rv, (v,) = run("vulkan", scene, "reference", seed=1000, frames=1, spp=1024)
    re, (e,) = run("embree", scene, "reference", seed=2000, frames=1, spp=1024)
    _, (e_same,) = run("embree", scene, "reference", seed=1000, frames=1, spp=1024)
    assert rv["timings"][0]["rays"].keys() == {"reference"}
    # Same seed: the same samples, so the same image to float precision but for the ties.
    same = np.isclose(v.rgb, e_same.rgb, rtol=1e-3, atol=1e-6).all(axis=2)
    assert same.mean() >= 0.995, 1 - same.mean()
    lv, le = luminance(v.rgb.astype(np.float64)), luminance(e.rgb.astype(np.float64))
    var = v.var.astype(np.float64) @ LUM**2 + e.var.astype(np.float64) @ LUM**2
    # The means agree within +-2% as an equivalence (TOST at 1%: the difference's 98% interval,
    # from both references' var channels, inside the margin), not as a failure to reject. 1024 spp
    # at 64x48 leave a standard error of 0.6% of petit_coin's mean (its small bright lights), so
    # +-2% is what these seeds can show; the same-seed comparison above is the tight check.
    diff, stderr = lv[same].mean() - le[same].mean(), np.sqrt(var[same].sum()) / same.sum()
    assert abs(diff) + stats.norm.ppf(0.99) * stderr < 0.02 * le[same].mean(), (diff, stderr)
    lv, le = np.where(same, lv, 0.0), np.where(same, le, 0.0)
    z = block_ztest(lv[None], le, np.where(same, var, 0.0), block=8, alpha=0.01)
    # Small bright lights make the per-pixel estimates heavy-tailed, so their sample variance
    # runs low at 1024 spp: 95% of blocks (2 of 48 may fail), as the Mitsuba comparison uses.
    assert z.passed_fraction >= 0.95, (
        f"{z.passed_fraction:.3f} of {z.blocks} blocks, worst |z| {z.worst:.1f} > {z.threshold:.1f}"
    )
    # The ray counts of the same seed agree too (to the ties' share).
    rays_same = run("embree", scene, "reference", seed=1000, frames=1, spp=1024)[0]["timings"][0]["rays"]["reference"]
    assert abs(rv["timings"][0]["rays"]["reference"] - rays_same) <= 0.005 * rays_same


VPL_RES = (48, 36)


def test_vpl_room_same_seed_same_vpls_rays_and_image_as_embree(run):
    """Instant radiosity (shaders/vpl.comp): the same light paths (fixed seed, Stream::Vpl), so
    the same light-path ray count every frame and the same VPL set, hence for the same seed the
    same rays and images as Embree for every method. The closed room has corners where two
    meshes meet, so cornell's tolerance applies (ties: 0.5% of rays and pixels)."""
    for method in METHODS:
        rv, iv = run("vulkan", "vpl_room", method, seed=3, frames=2, res=VPL_RES)
        re, ie = run("embree", "vpl_room", method, seed=3, frames=2, res=VPL_RES)
        assert len(rv["timings"]) == len(re["timings"]) == 2
        for tv, te in zip(rv["timings"], re["timings"]):
            assert te["light_path_rays"] > 0 and tv["light_path_rays"] == te["light_path_rays"], (method, tv["frame"])
            assert "vpl" in tv["ms"]
            for k in ("initial", "spatial", "final"):
                assert abs(tv["rays"][k] - te["rays"][k]) <= 0.005 * max(te["rays"][k], 1), (
                    method,
                    tv["rays"],
                    te["rays"],
                )
        for a, b in zip(iv, ie):
            close = np.isclose(a.rgb, b.rgb, rtol=1e-4, atol=1e-6 * b.rgb.max()).all(axis=2)
            assert close.mean() >= 0.995, (method, 1 - close.mean())


def test_vpl_room_reference_matches_the_embree_reference_same_seed(run):
    """The reference sees the same VPLs: the same samples for the same seed, so the same image to
    float precision but for ties (as test_reference_matches_the_embree_reference; here also
    shadow rays to VPLs on a wall near the ceiling, grazing it: 1 pixel of 1728 at 16 spp)."""
    rv, (v,) = run("vulkan", "vpl_room", "reference", seed=3, frames=1, spp=16, res=VPL_RES)
    re, (e,) = run("embree", "vpl_room", "reference", seed=3, frames=1, spp=16, res=VPL_RES)
    tv, te = rv["timings"][0], re["timings"][0]
    assert te["light_path_rays"] > 0 and tv["light_path_rays"] == te["light_path_rays"]
    assert abs(tv["rays"]["reference"] - te["rays"]["reference"]) <= 0.005 * te["rays"]["reference"]
    same = np.isclose(v.rgb, e.rgb, rtol=1e-3, atol=1e-6).all(axis=2)
    assert same.mean() >= 0.995, 1 - same.mean()


@pytest.mark.parametrize("method", METHODS)
def test_each_method_agrees_with_embree_within_half_a_percent(run, method):
    """Agreement as an equivalence bound: the whole image's luminance of the last frame, Vulkan /
    Embree - 1 paired by seed (8 seeds), within +-0.5% by TOST at 1%. Paired, because disjoint
    seeds spread ~5% a seed on petit_coin at 64x48: showing 0.5% that way would take ~1600."""
    seeds = range(8)
    ratio = {
        s: luminance(run("vulkan", "petit_coin", method, seed=s)[1][-1].rgb.astype(np.float64)).sum()
        / luminance(run("embree", "petit_coin", method, seed=s)[1][-1].rgb.astype(np.float64)).sum()
        - 1
        for s in seeds
    }
    d = one_sample(ratio)
    assert d.tost_p(0.005) < 0.01, f"{method}: Vulkan / Embree - 1 = {d.describe()}"


def test_wyman2021_equals_restir_in_a_static_scene(run):
    for seed in (0, 7):
        _, a = run("vulkan", "cornell", "restir", seed=seed, frames=3)
        _, b = run("vulkan", "cornell", "wyman2021", seed=seed, frames=3)
        for fa, fb in zip(a, b):
            assert np.array_equal(fa.rgb, fb.rgb)


@pytest.mark.parametrize("method", ["tokuyoshi2024", "reference"])
def test_raw_ray_baseline_times_the_frames_rays_and_leaves_the_render_alone(run, method):
    """--raw-ray-baseline: a submission after each frame traces the frame's shadow-ray count
    bare (shaders/raw_rays.comp) and times it (raw_ray_ms). It must not disturb the sequence:
    the frames equal those rendered without it, bit for bit."""
    frames = 1 if method == "reference" else 3
    rb, ib = run("vulkan", "moving_occluder", method, seed=5, frames=frames, spp=16, extra=("--raw-ray-baseline",))
    rp, ip = run("vulkan", "moving_occluder", method, seed=5, frames=frames, spp=16)
    assert all(t["raw_ray_ms"] > 0 and t["shadow_rays"] > 0 for t in rb["timings"])
    assert all("raw_ray_ms" not in t for t in rp["timings"])
    assert [t["rays"] for t in rb["timings"]] == [t["rays"] for t in rp["timings"]]
    for a, b in zip(ib, ip):
        assert np.array_equal(a.rgb, b.rgb)


@pytest.mark.parametrize(
    "method, scene", [("tokuyoshi2024", "moving_occluder"), ("reference", "cornell"), ("restir", "vpl_room")]
)
def test_validation_layer_reports_no_error(run, method, scene):
    """--validate: VK_LAYER_KHRONOS_validation and a debug messenger counting its messages; the
    binary exits 4 on any error (run() asserts exit 0)."""
    record, _ = run(
        "vulkan", scene, method, seed=1, frames=2 if method != "reference" else 1, spp=16, extra=("--validate",)
    )
    assert record["validation"]["enabled"] is True
    assert record["validation"]["errors"] == 0, record["validation"]["messages"]
