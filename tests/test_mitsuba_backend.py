"""The Mitsuba 3 backend (renderers/mitsuba): the same methods as Embree, drawn with the same
random numbers, and Mitsuba's own `direct` integrator as an independent reference.

Small images (64x48) and few frames keep the file short on 2 cores; the first llvm JIT
compile of each kernel is cached in $HOME/.drjit."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from render_helpers import require

from core.exr import ALBEDO, NORMAL, read_exr
from core.rec709 import REC709, luminance
from pipeline.analysis.significance import one_sample
from pipeline.job_scene import attach_interchange
from pipeline.metrics.ztest import block_ztest
from pipeline.scenes_index import resolve
from pipeline.usd.loader import load_scene
from renderers.base import Job
from renderers.registry import get

RES = (64, 48)
LUMA2 = REC709**2
METHODS = ("restir", "bitterli2020", "wyman2021", "tokuyoshi2024", "tokuyoshi2024+bitterli2020", "tokuyoshi2024-rgb")


def mitsuba():
    return require("mitsuba")


@pytest.fixture(scope="module")
def render(render_cache):
    def go(backend, scene, method, seed=0, frames=1, spp=64, res=RES, **sets):
        def make(out):
            job = attach_interchange(
                Job(
                    scene=str(resolve(scene)),
                    backend=backend,
                    method=method,
                    out=str(out),
                    params=sets,
                    seed=seed,
                    frames=frames,
                    spp=spp,
                    resolution=tuple(res),
                )
            )
            renderer = mitsuba() if backend == "mitsuba" else get(backend)
            return renderer.render(job)

        key = ("plugin", backend, scene, method, seed, frames, spp, tuple(res), tuple(sorted(sets.items())))
        return render_cache.get(key, make)

    return go


def edge_pixels(scene_name: str, res=RES) -> np.ndarray:
    """Pixels with a 4-neighbour on another mesh or the background: where two ray-triangle routines
    (Embree's, Mitsuba's) may disagree on which surface a pixel-centre ray hits (cracks, silhouettes)."""
    from renderers.mitsuba.passes import Frame, gbuffer

    scene = load_scene(resolve(scene_name), resolution=res)
    s = gbuffer(scene, Frame(scene, 0))
    mesh = s.mesh.numpy().reshape(res[1], res[0])
    pad = np.pad(mesh, 1, mode="edge")
    edge = np.zeros_like(mesh, dtype=bool)
    for dy, dx in ((-1, 0), (1, 0), (0, -1), (0, 1)):
        edge |= pad[1 + dy : 1 + dy + res[1], 1 + dx : 1 + dx + res[0]] != mesh
    return edge


def test_sensor_rays_are_the_pipelines_primary_rays():
    from pipeline.camera_rays import primary_ray
    from renderers.mitsuba.env import load
    from renderers.mitsuba.scene import geometry_scene

    mi, dr, _, _ = load()
    mitsuba()
    scene = load_scene(resolve("petit_coin"), resolution=RES)
    geometry, _ = geometry_scene(scene, 0)
    pixels = [(0, 0), (63, 0), (0, 47), (63, 47), (17, 30)]
    pos = mi.Point2f([(x + 0.5) / RES[0] for x, _ in pixels], [(y + 0.5) / RES[1] for _, y in pixels])
    ray, _ = geometry.sensors()[0].sample_ray(0.0, 0.0, pos, mi.Point2f(0.5, 0.5))
    d = np.stack([ray.d.x.numpy(), ray.d.y.numpy(), ray.d.z.numpy()], -1)
    o = np.stack([ray.o.x.numpy(), ray.o.y.numpy(), ray.o.z.numpy()], -1)
    for k, (x, y) in enumerate(pixels):
        origin, direction = primary_ray(scene, 0, x, y)
        assert np.allclose(d[k], direction, atol=2e-6), (x, y, d[k], direction)
        # Mitsuba starts camera rays on the near plane: on the same line
        assert np.allclose(np.cross(o[k] - origin, direction), 0, atol=1e-5)


@pytest.mark.parametrize(
    "scene,mitsuba_spp",
    [("cornell", 256), ("colour_leak", 256), ("hard_cases", 256), ("many_lights", 256), ("petit_coin", 64)],
)
def test_mitsuba_reference_agrees_with_the_embree_reference(render, scene, mitsuba_spp):
    e = read_exr(render("embree", scene, "reference", seed=1000, spp=2048).frames[0])
    res = render("mitsuba", scene, "reference", seed=1001, spp=mitsuba_spp)
    assert res.record["variant"] == "llvm_ad_rgb"
    m = read_exr(res.frames[0])
    assert m.var is not None and np.isfinite(m.var).all() and (m.var >= 0).all()
    edge = edge_pixels(scene)
    assert edge.mean() < 0.3  # 64x48: silhouettes are a large share of the pixels
    keep = ~edge
    le, lm = luminance(e.rgb), luminance(m.rgb)
    rel = lm[keep].sum() / le[keep].sum() - 1
    assert abs(rel) < 0.01, f"{scene}: Mitsuba's reference mean is {rel:+.2%} off Embree's"
    # Edge pixels are replaced by Embree's value (and zero variance) so that they do not count.
    lm_t = np.where(keep, lm, le)
    var = np.where(keep, e.var @ LUMA2 + m.var @ LUMA2, 0.0)
    z = block_ztest(lm_t[None], le, var, block=8, alpha=0.01)
    # Sidak-corrected over all blocks at 1%; allow 5% of blocks for the heavy tails of the
    # Embree reference's variance estimate with small, bright lights (petit_coin).
    assert z.passed_fraction >= 0.95, f"{scene}: {z.passed_fraction:.3f} of {z.blocks} blocks, worst |z| {z.worst:.1f}"


def test_reference_samples_are_split_across_the_lighting_scenes_by_power():
    """The job's spp are the frame's samples a pixel in all: split in proportion to power, at
    least two a lighting scene (each needs its own variance of the mean)."""
    from renderers.mitsuba.reference import MIN_SAMPLES, allocate, group_power, groups

    mitsuba()
    n = allocate(1024, np.array([1.0, 3.0, 0.0, 4.0]))
    assert sum(n) == 1024 and min(n) >= MIN_SAMPLES
    assert n[2] == MIN_SAMPLES and abs(n[3] / n[1] - 4 / 3) < 0.01
    assert sum(allocate(5, np.ones(4))) == 4 * MIN_SAMPLES  # fewer spp than the minimum needs
    scene = load_scene(resolve("petit_coin"), resolution=(16, 12))
    power = group_power(scene, 0, groups(scene))
    assert len(power) == len(scene.lights) and (power > 0).all()
    # a shapeless light (point, directional, tiny sphere) cannot shadow or be hit: such lights
    # share one scene; every other light has its own
    from renderers.mitsuba.reference import shapeless

    hard = load_scene(resolve("hard_cases"), resolution=(16, 12))
    flat = shapeless(hard, 0)
    assert any(flat) and not all(flat)
    assert all(flat[j] for j, l in enumerate(hard.lights) if l.type in ("point", "distant"))
    scenes = groups(hard)
    assert ([j for j in range(len(flat)) if flat[j]], False) in scenes
    assert len(scenes) == flat.count(False) + 1 + bool(hard.emissive_meshes)


def test_reference_variance_is_the_variance_of_its_mean():
    """Two references of different seeds: sum (a - b)^2 estimates sum (var_a + var_b) when var is
    the variance of the mean under the allocation. Cornell with its light split into three (one 4x
    brighter): 48 spp go 8 / 32 / 8 to the three lighting scenes. Over the ~1000 lit pixels of
    40x30 the ratio of the sums came out 0.82-1.15 over 5 seed pairs (sd ~0.1); [0.7, 1.4] is ~3 sd,
    while a variance that mixed up the allocation (spp for n_g) would be off by a factor 1.5-6.
    (petit_coin's small bright spheres give this ratio tails too heavy to test: 0.6-2.7 over 5
    pairs, with the old full-spp reference as well.)"""
    import dataclasses

    from renderers.mitsuba.reference import allocate, group_power, groups, render_reference

    mitsuba()
    scene = load_scene(resolve("cornell"), resolution=(40, 30))
    light = scene.lights[0]

    def moved(dx, k):
        m = light.to_world.copy()
        m[:, 0, 3] += dx
        return dataclasses.replace(light, to_world=m, radiance=np.asarray(light.radiance) * k)

    scene = dataclasses.replace(scene, lights=[moved(-0.3, 0.5), moved(0.0, 2.0), moved(0.3, 0.5)])
    assert allocate(48, group_power(scene, 0, groups(scene))) == [8, 32, 8]
    a = render_reference(scene, 0, 48, 11, 0)
    b = render_reference(scene, 0, 48, 12, 0)
    # per channel: var.R/G/B are each channel's variance (the channels of a sample covary, so a
    # luminance variance would need the covariances too)
    ratio = ((a[0] - b[0]) ** 2).sum(axis=(0, 1)) / (a[1] + b[1]).sum(axis=(0, 1))
    assert ((0.7 < ratio) & (ratio < 1.4)).all(), ratio


SEEDS = range(8)


@pytest.mark.parametrize("method", METHODS)
def test_each_method_matches_embree_seed_for_seed(render, method):
    """Same seed, same random numbers: the rays traced and the images agree with Embree's."""
    edge = edge_pixels("cornell")
    m_stack, e_stack = [], []
    for seed in SEEDS:
        e = render("embree", "cornell", method, seed=seed, frames=3)
        m = render("mitsuba", "cornell", method, seed=seed, frames=3)
        for te, tm in zip(e.record["timings"], m.record["timings"]):
            for key in ("initial", "spatial", "final"):
                # identical but for a rare float-rounding decision (a neighbour offset at a .5 boundary)
                assert abs(te["rays"][key] - tm["rays"][key]) <= max(2, 0.01 * te["rays"][key]), (seed, key, te, tm)
            assert tm["rays_per_pixel"] == pytest.approx(tm["shadow_rays"] / np.prod(RES))
        fm, fe = read_exr(m.frames[-1]), read_exr(e.frames[-1])
        assert np.isfinite(fm.rgb).all() and (fm.rgb >= 0).all()
        assert ((fm.aux["vbar"] >= 0) & (fm.aux["vbar"] <= 1)).all()
        assert not ((fm.aux["M"] == 0) & (fm.aux["W"] > 0)).any()
        m_stack.append(luminance(fm.rgb))
        e_stack.append(luminance(fe.rgb))
        # away from edge pixels the two images are the same up to float rounding
        diff = np.abs(fm.rgb - fe.rgb) > 1e-3 * (1e-2 + np.abs(fe.rgb))
        assert (diff.any(-1) & ~edge).mean() < 0.005, f"seed {seed}: {int((diff.any(-1) & ~edge).sum())} pixels differ"
    # Agreement as an equivalence bound: the whole image's luminance (edges left out), paired by
    # seed, within +-0.5% by TOST at 1% (the 98% interval of the mean ratio inside the margin).
    keep = ~edge
    d = one_sample({s: m[keep].sum() / e[keep].sum() - 1 for s, m, e in zip(SEEDS, m_stack, e_stack)})
    assert d.tost_p(0.005) < 0.01, f"{method}: Mitsuba / Embree - 1 = {d.describe()}"


def test_object_and_camera_motion_match_embree(render):
    e = render("embree", "moving_occluder", "tokuyoshi2024", seed=4, frames=4)
    m = render("mitsuba", "moving_occluder", "tokuyoshi2024", seed=4, frames=4)
    assert [t["rays"] for t in e.record["timings"]] == [t["rays"] for t in m.record["timings"]]
    for fe, fm in zip(e.frames, m.frames):
        assert np.allclose(read_exr(fe).rgb, read_exr(fm).rgb, rtol=1e-3, atol=1e-5)


def test_schedules_and_mis_modes_follow_embree(render):
    for sets in (
        {"rays": "fraction", "spatial_fraction": 0.25},
        {"rays": "age", "spatial_k": 3},
        {"mis": "pairwise", "spatial_k": 2},
        {"mis": "1/M"},
    ):
        e = render("embree", "hard_cases", "tokuyoshi2024", seed=2, frames=3, **sets)
        m = render("mitsuba", "hard_cases", "tokuyoshi2024", seed=2, frames=3, **sets)
        for te, tm in zip(e.record["timings"], m.record["timings"]):
            for key in ("initial", "spatial", "final"):
                assert abs(te["rays"][key] - tm["rays"][key]) <= max(2, 0.01 * te["rays"][key]), (sets, te, tm)
        a, b = luminance(read_exr(e.frames[-1]).rgb), luminance(read_exr(m.frames[-1]).rgb)
        assert abs(b.mean() / a.mean() - 1) < 2e-3, sets


def test_tokuyoshi2024_rgb_keeps_the_luminance_of_tokuyoshi2024(render):
    a = read_exr(render("mitsuba", "colour_leak", "tokuyoshi2024", seed=3, frames=2).frames[-1]).rgb
    b = read_exr(render("mitsuba", "colour_leak", "tokuyoshi2024-rgb", seed=3, frames=2).frames[-1]).rgb
    assert np.allclose(luminance(a), luminance(b), rtol=1e-4, atol=1e-7)
    assert not np.allclose(a, b)


def test_features_are_declared_and_cone_lights_refused_by_the_reference():
    import dataclasses

    from core.features import features
    from renderers.mitsuba.plugin import scene_problems

    r = mitsuba()
    assert "vpl" in r.features
    for name in ("vpl_room", "cornell", "petit_coin", "moving_occluder"):
        scene = load_scene(resolve(name))
        assert features(scene) <= r.features, name
        assert not scene_problems(scene, "reference"), name
    scene = load_scene(resolve("vpl_room"))
    scene.lights[0] = dataclasses.replace(scene.lights[0], type="distant", angle_deg=5.0)
    assert any("angle > 0" in p for p in scene_problems(scene, "reference"))
    assert not scene_problems(scene, "restir")


VPL_RES = (32, 24)


def test_vpls_are_the_scenes_emitters_followed_by_the_deposited_lights():
    from core.emitters import emitter_records
    from renderers.mitsuba.instant_radiosity import frame_records
    from renderers.mitsuba.scene import geometry_scene

    mitsuba()
    scene = load_scene(resolve("vpl_room"), resolution=VPL_RES)
    base = emitter_records(scene, 0)
    records, rays = frame_records(scene, 0, base, geometry_scene(scene, 0))
    again, _ = frame_records(scene, 0, base, geometry_scene(scene, 0))
    assert np.array_equal(records, again)  # a fixed seed: part of the scene
    assert rays == scene.vpl.count  # one disk light: every path traces its ray
    assert np.array_equal(records[: len(base)], base)
    vpl = records[len(base) :]
    assert 0 < len(vpl) <= scene.vpl.count and (vpl[:, 0] == 6).all()
    assert np.allclose(np.linalg.norm(vpl[:, 10:13], axis=1), 1, atol=1e-6)
    assert (vpl[:, 18] > 0).all()
    assert np.allclose(vpl[:, 18], (vpl[:, 13:16] @ [0.2126, 0.7152, 0.0722]) * np.pi, rtol=1e-5)
    paths = -(vpl[:, 19] + 1e6)
    assert (np.diff(paths) > 0).all() and (paths == np.round(paths)).all()  # path order


@pytest.mark.parametrize("seed", [0, 7])
def test_instant_radiosity_matches_embree_seed_for_seed(render, seed):
    """vpl_room, 2 frames: the same light paths (light_path_rays), the same shadow rays per pass and
    the same images as Embree for every method, to the tolerance of the cornell same-seed test."""
    edge = edge_pixels("vpl_room", VPL_RES)
    for method in METHODS:
        e = render("embree", "vpl_room", method, seed=seed, frames=2, res=VPL_RES)
        m = render("mitsuba", "vpl_room", method, seed=seed, frames=2, res=VPL_RES)
        for te, tm in zip(e.record["timings"], m.record["timings"]):
            assert tm["light_path_rays"] == te["light_path_rays"] > 0, (method, te, tm)
            for key in ("initial", "spatial", "final"):
                assert abs(te["rays"][key] - tm["rays"][key]) <= max(2, 0.01 * te["rays"][key]), (method, key, te, tm)
        for ff_e, ff_m in zip(e.frames, m.frames):
            fe, fm = read_exr(ff_e), read_exr(ff_m)
            assert np.isfinite(fm.rgb).all() and (fm.rgb >= 0).all()
            diff = np.abs(fm.rgb - fe.rgb) > 1e-3 * (1e-2 + np.abs(fe.rgb))
            assert (diff.any(-1) & ~edge).mean() < 0.005, f"{method}: {int((diff.any(-1) & ~edge).sum())} pixels differ"
            assert abs(luminance(fm.rgb).mean() / luminance(fe.rgb).mean() - 1) < 2e-3, method


def test_vpl_reference_agrees_with_the_embree_reference(render):
    """The VPL scene's reference: Mitsuba's direct integrator for the disk light plus the exact sum
    over the VPLs (this project's evaluation, documented in render.json) against Embree's estimator."""
    from renderers.mitsuba.instant_radiosity import vpl_sum
    from renderers.mitsuba.scene import geometry_scene

    e = render("embree", "vpl_room", "reference", seed=1000, spp=8192, res=VPL_RES)
    res = render("mitsuba", "vpl_room", "reference", seed=1001, spp=256, res=VPL_RES)
    t = res.record["timings"][0]
    assert t["light_path_rays"] == e.record["timings"][0]["light_path_rays"] > 0
    assert "exact sum" in res.record["reference_vpl"]
    scene = load_scene(resolve("vpl_room"), resolution=VPL_RES)
    share, _, _, count = vpl_sum(scene, 0, geometry_scene(scene, 0))
    assert count == t["vpls"] > 0
    mimg, eimg = read_exr(res.frames[0]), read_exr(e.frames[0])
    le, lm = luminance(eimg.rgb), luminance(mimg.rgb)
    assert luminance(share).sum() > 0.2 * le.sum()  # the VPLs carry a real share of the light
    keep = ~edge_pixels("vpl_room", VPL_RES)
    rel = lm[keep].sum() / le[keep].sum() - 1
    assert abs(rel) < 0.005, f"Mitsuba's VPL reference mean is {rel:+.2%} off Embree's"
    var = np.where(keep, eimg.var @ LUMA2 + mimg.var @ LUMA2, 0.0)
    z = block_ztest(np.where(keep, lm, le)[None], le, var, block=8, alpha=0.01)
    # 12 blocks; one may fail: Embree's sampled estimate of the clamped VPL terms has heavy tails
    # (2 of 5 Embree seeds at 8192 spp put one block at |z| 3.5-4.6, which agrees to 0.1% at 32768 spp).
    assert z.passed_fraction >= 0.9, f"{z.passed_fraction:.3f} of {z.blocks} blocks, worst |z| {z.worst:.1f}"


def test_command_line_and_outputs_follow_the_embree_contract(render, tmp_path):
    out = tmp_path / "cli"
    exe = Path(sys.executable).with_name("visreuse")
    p = subprocess.run(
        [
            str(exe),
            "render",
            "cornell",
            "--backend",
            "mitsuba",
            "--method",
            "tokuyoshi2024",
            "--out",
            str(out),
            "--frames",
            "2",
            "--resolution",
            "64x48",
            "--seed",
            "5",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    record = json.loads((out / "render.json").read_text())
    embree = render("embree", "cornell", "tokuyoshi2024", seed=5, frames=2).record
    # "passes_loops" is Embree's own: which of its two loop implementations ran
    assert set(embree) - {"set", "passes_loops"} <= set(record), set(embree) - set(record)
    assert record["backend"] == "mitsuba" and record["variant"] == "llvm_ad_rgb"
    assert record["frame_files"] == ["frame_0000.exr", "frame_0001.exr"]
    for t in record["timings"]:
        assert set(t["rays"]) == {"initial", "spatial", "final"} and "total" in t["ms"]
    f = read_exr(out / "frame_0001.exr")
    assert set(f.aux) == {"vbar", "W", "M", *ALBEDO, *NORMAL}
    assert f.attributes["backend"] == "mitsuba" and f.attributes["method"] == "tokuyoshi2024"
    assert str(f.attributes["frame"]) == "1" and str(f.attributes["seed"]) == "5"
    ref = render("mitsuba", "cornell", "reference", seed=1001, spp=256)
    assert set(ref.record["timings"][0]["rays"]) == {"reference"}
    assert read_exr(ref.frames[0]).var is not None


def test_render_many_shares_the_scene_and_isolates_failures(render, tmp_path):
    """render_many renders jobs of one scene in one session (the interchange read once, its
    geometry and emitters built once): the images are render()'s, and a job that fails (here an
    unknown method) fails alone."""
    from core import interchange

    r = mitsuba()
    scene = load_scene(resolve("moving_occluder"), resolution=RES)
    folder = tmp_path / "scene"
    interchange.write(scene, folder)
    jobs = [
        attach_interchange(
            Job(
                scene=str(resolve("moving_occluder")),
                backend="mitsuba",
                method=m,
                out=str(tmp_path / f"{i}-{m}"),
                seed=s,
                frames=2,
                resolution=RES,
                interchange=str(folder),
            )
        )
        for i, (m, s) in enumerate([("tokuyoshi2024", 4), ("no-such-method", 4), ("restir", 5)])
    ]
    results = list(r.render_many(jobs))
    assert [j.method for j, _ in results] == [j.method for j in jobs]
    assert isinstance(results[1][1], Exception) and "no-such-method" in str(results[1][1])
    for (_, res), (method, seed) in zip([results[0], results[2]], [("tokuyoshi2024", 4), ("restir", 5)]):
        alone = render("mitsuba", "moving_occluder", method, seed=seed, frames=2)
        for a, b in zip(res.frames, alone.frames):
            assert np.array_equal(read_exr(a).rgb, read_exr(b).rgb), (method, a)


def test_raw_ray_baseline_times_the_frames_shadow_rays(tmp_path):
    r = mitsuba()
    job = attach_interchange(
        Job(
            scene=str(resolve("cornell")),
            backend="mitsuba",
            method="tokuyoshi2024",
            out=str(tmp_path / "raw"),
            seed=1,
            frames=2,
            resolution=(32, 24),
        )
    )
    timings = r.render(job, raw_ray_baseline=True).record["timings"]
    assert all(t["raw_ray_ms"] > 0 and t["shadow_rays"] > 0 for t in timings)
    assert set(timings[0]["ms"]) == {"bvh", "emitters", "gbuffer", "initial", "temporal", "spatial", "shade", "total"}


def test_emitter_tables_are_built_once_for_what_holds_still():
    """The frame's emitter table is the same object while nothing emitting moves; a moving light
    gets a new table with its new records, keeping the alias table while the powers are equal."""
    import dataclasses

    from core.emitters import emitter_records
    from renderers.mitsuba.passes import EmitterCache

    mitsuba()
    cornell = load_scene(resolve("cornell"), resolution=(16, 12))
    cache = EmitterCache(cornell, 10.0)
    assert cache.static and cache.table(0) is cache.table(3)
    moving = load_scene(resolve("moving_occluder"), resolution=(16, 12))
    cache = EmitterCache(moving, 10.0)
    assert not cache.static and cache.table(0) is cache.table(1)  # only a non-emitting box moves
    light = moving.lights[0]
    shifted = light.to_world.copy()
    shifted[1:, :3, 3] += 0.1 * np.arange(1, len(shifted))[:, None]  # translated: same power
    scene = dataclasses.replace(moving, lights=[dataclasses.replace(light, to_world=shifted)])
    cache = EmitterCache(scene, 10.0)
    first, second = cache.table(0), cache.table(1)
    assert second is not first and second.alias_arrays is first.alias_arrays
    assert np.array_equal(second.records, emitter_records(scene, 1))
