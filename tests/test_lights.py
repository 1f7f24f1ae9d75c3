"""Spot (UsdLux.ShapingAPI) and dome lights (issue 18) against closed forms and across backends.

Tiny stages authored at test time: a 2 x 2 floor (albedo 0.18, y = 0) seen from above."""

from __future__ import annotations

import numpy as np
import OpenImageIO as oiio
import pytest
from pxr import Gf, Sdf, UsdGeom, UsdLux
from render_helpers import require
from usd_builders import floor_from_above, minimal_stage, save

from core.emitter_shaping import shaping_factor
from core.emitters import emitter_records
from core.exr import read_exr
from pipeline.camera_rays import primary_ray
from pipeline.job_scene import attach_interchange
from pipeline.usd.loader import load_scene
from renderers.base import Job

ALBEDO = 0.18
RES = (24, 18)


def stage_with(tmp_path, name="s.usda"):
    return floor_from_above(tmp_path / name, RES)


def render(backend, path, out, method="reference", spp=64, seed=0):
    job = attach_interchange(
        Job(scene=str(path), backend=backend, method=method, out=str(out), params={}, seed=seed, frames=1, spp=spp)
    )
    return read_exr(require(backend).render(job).frames[-1])


@pytest.mark.parametrize("backend", ["embree", "vulkan", "mitsuba"])
def test_constant_dome_over_a_lambertian_plane_shows_albedo_times_L(tmp_path, backend):
    """Irradiance pi L from the upper hemisphere: the plane shows albedo * L; a miss shows L.
    Tolerance: 5 standard errors of the image mean from the reported per-pixel variances."""
    st = stage_with(tmp_path)
    UsdLux.DomeLight.Define(st, "/World/Dome").CreateIntensityAttr(2.0)
    img = render(backend, save(st), tmp_path / backend, spp=128)
    rgb = img.rgb.astype(np.float64)[..., 0]
    sky = rgb > 1.999
    assert sky.any() and np.allclose(rgb[sky], 2.0)
    floor = ~sky
    mean = rgb[floor].mean()
    se = np.sqrt(img.var[..., 0][floor].mean() / floor.sum())
    assert abs(mean - ALBEDO * 2.0) < 5 * se + 1e-6, (mean, se)


def test_spot_falloff_across_a_plane_is_the_usdlux_formula(tmp_path):
    """A point spot (sphere of radius 0) has no noise: the reference equals albedo/pi * I *
    shaping(dir) * cos / d^2 at each pixel's floor point, the shaping evaluated in numpy
    (core/emitter_shaping.py, the schema's formulas), across the hard, soft and tinted parts."""
    st = stage_with(tmp_path)
    spot = UsdLux.SphereLight.Define(st, "/World/Spot")
    spot.CreateRadiusAttr(0.0)
    spot.CreateIntensityAttr(3.0)
    spot.AddTranslateOp().Set(Gf.Vec3d(0.3, 1.0, -0.2))
    spot.AddRotateXOp().Set(-80.0)  # -Z tipped onto the floor: an asymmetric pool
    api = UsdLux.ShapingAPI.Apply(spot.GetPrim())
    api.CreateShapingConeAngleAttr(30.0)
    api.CreateShapingConeSoftnessAttr(0.4)
    api.CreateShapingFocusAttr(2.0)
    api.CreateShapingFocusTintAttr(Gf.Vec3f(0.2, 0.0, 0.0))
    path = save(st)
    scene = load_scene(path)
    rec = emitter_records(scene, 0)[0].astype(np.float64)
    got = render("embree", path, tmp_path / "e").rgb.astype(np.float64)
    W, H = RES
    want = np.zeros((H, W, 3))
    for py in range(H):
        for px in range(W):
            o, d = primary_ray(scene, 0, px, py)
            x = o + (-o[1] / d[1]) * d
            if abs(x[0]) > 1 or abs(x[2]) > 1:
                continue
            w = rec[1:4] - x
            dist = np.linalg.norm(w)
            want[py, px] = ALBEDO / np.pi * 3.0 * shaping_factor(rec, -w / dist)[0] * (w[1] / dist) / dist**2
    soft = (want[..., 1] > 0) & (want[..., 1] < 0.9 * want[..., 1].max())
    assert soft.sum() > 5 and (want[..., 1] == 0).any()  # hard-off, soft and full parts seen
    assert want[..., 0].min() >= 0 and (want[..., 0] > want[..., 1]).any()  # the red tint
    assert np.allclose(got, want, rtol=1e-3, atol=1e-6)


def test_mitsubas_reference_of_a_spot_beside_a_plain_light_agrees_with_embrees(tmp_path):
    """Mitsuba's reference: the plain rect light through Mitsuba's own emitter and integrator,
    the shaped one through this backend's own light sampling (own_reference.py, recorded in
    render.json). Per-block Z-test against Embree's reference: the variance of the difference is
    the sum of both references' variances of the mean; Sidak-corrected at 1%."""
    from pipeline.metrics.ztest import block_ztest

    path = textured_dome_stage(tmp_path, spot=True, dome=False)
    e = render("embree", path, tmp_path / "e", spp=256, seed=1)
    job = attach_interchange(
        Job(
            scene=str(path),
            backend="mitsuba",
            method="reference",
            out=str(tmp_path / "m"),
            params={},
            seed=2,
            frames=1,
            spp=256,
        )
    )
    result = require("mitsuba").render(job)
    assert result.record["reference_own_sampling"]["lights"] == ["/World/Spot"]
    m = read_exr(result.frames[-1])
    assert e.rgb.mean() > 0
    for c in range(3):
        z = block_ztest(m.rgb[None, :, :, c], e.rgb[..., c], e.var[..., c] + m.var[..., c], block=6)
        assert z.passed_fraction == 1.0, (c, z.worst, z.threshold)


def write_sky(path, sun=None):
    tex = np.full((16, 32, 3), 0.2, np.float32)
    tex[:8, :, 2] = 0.6  # a bluer upper half: the map is not constant
    tex[2:6, 4:10, 0] = 3.0  # and a red patch in the sky: its orientation shows
    if sun is not None:
        tex[:] = 0.0
        tex[sun] = 1e6
    oiio.ImageBuf(tex).write(str(path))
    return tex


def textured_dome_stage(tmp_path, sun=None, wall=True, spot=False, dome=True):
    st = stage_with(tmp_path)
    if not dome:
        fill = UsdLux.RectLight.Define(st, "/World/Fill")
        fill.AddTranslateOp().Set(Gf.Vec3d(0.4, 1.5, -0.3))
        fill.AddRotateXOp().Set(-90.0)
        fill.CreateIntensityAttr(3.0)
    if spot:
        rect = UsdLux.RectLight.Define(st, "/World/Spot")
        rect.AddTranslateOp().Set(Gf.Vec3d(-0.3, 1.2, 0.1))
        rect.AddRotateXOp().Set(-70.0)
        rect.CreateIntensityAttr(20.0)
        rect.CreateColorAttr(Gf.Vec3f(1.0, 0.6, 0.2))
        api = UsdLux.ShapingAPI.Apply(rect.GetPrim())
        api.CreateShapingConeAngleAttr(25.0)
        api.CreateShapingConeSoftnessAttr(0.5)
        api.CreateShapingFocusAttr(1.5)
    if dome:
        write_sky(tmp_path / "sky.exr", sun)
        sky = UsdLux.DomeLight.Define(st, "/World/Dome")
        sky.CreateTextureFileAttr().Set(Sdf.AssetPath("sky.exr"))
        sky.AddRotateYOp().Set(30.0)
    if not wall:
        return save(st)
    # A wall on the floor: what of the sky it hides depends on the map's orientation.
    wall = UsdGeom.Mesh.Define(st, "/World/Wall")
    wall.GetPointsAttr().Set([(0.3, 0, 1), (0.3, 0, -1), (0.3, 0.8, -1), (0.3, 0.8, 1)])
    wall.GetFaceVertexCountsAttr().Set([4])
    wall.GetFaceVertexIndicesAttr().Set([0, 1, 2, 3])
    wall.GetSubdivisionSchemeAttr().Set("none")
    return save(st)


def test_textured_dome_gives_the_same_images_on_every_backend(tmp_path):
    """One definition of the dome's sampling (core/environment.py) in C++, GLSL and Dr.Jit:
    the same seeds give the same ReSTIR images to float round-off (with a shaped rect light)."""
    path = textured_dome_stage(tmp_path, spot=True)
    imgs = {
        b: render(b, path, tmp_path / b, method="restir").rgb.astype(np.float64)
        for b in ("embree", "vulkan", "mitsuba")
    }
    assert imgs["embree"].mean() > 0
    for b in ("vulkan", "mitsuba"):
        assert np.allclose(imgs[b], imgs["embree"], rtol=1e-3, atol=1e-5), b


def test_textured_dome_reference_agrees_with_mitsubas_envmap_and_direct_integrator(tmp_path):
    """Embree's reference (our texel alias table) against Mitsuba's own `envmap` emitter sampled
    by its own `direct` integrator (emitter + BSDF sampling, MIS) on the same stage. Per-block
    Z-test (8 x 8 px): the variance of the difference is the sum of both references' reported
    variances of the mean; Sidak-corrected at 1% over the blocks. The envmap's bilinear seams
    sit at the map's texel rows (the horizon here, cos = 0 on the floor) and columns (a uniform
    band), bilinear ramps that keep each seam's mean. A wall on the floor makes the image depend
    on the map's orientation (a mirrored map fails this test)."""
    from pipeline.metrics.ztest import block_ztest

    path = textured_dome_stage(tmp_path)
    e = render("embree", path, tmp_path / "e", spp=256, seed=1)
    m = render("mitsuba", path, tmp_path / "m", spp=256, seed=2)
    for c in range(3):
        z = block_ztest(m.rgb[None, :, :, c], e.rgb[..., c], e.var[..., c] + m.var[..., c], block=6)
        assert z.passed_fraction == 1.0, (c, z.worst, z.threshold)
    floor = e.var[..., 2] > 0
    assert floor.sum() > 50
    assert m.rgb[floor].mean() == pytest.approx(e.rgb[floor].mean(), rel=0.01)


def test_a_sun_texel_a_million_times_the_rest_is_found_and_unbiased(tmp_path):
    """A black dome but for one texel: the alias table picks that texel always, so the reference
    is the texel's irradiance integral (midpoint rule over the texel, numpy), finite everywhere."""
    row, col = 3, 9
    path = textured_dome_stage(tmp_path, sun=(row, col), wall=False)
    scene = load_scene(path)
    dome = scene.lights[0]
    m = dome.to_world[0][:3, :3]
    k = 64
    x = (col + (np.arange(k) + 0.5) / k) / 32
    c0, c1 = np.cos(np.pi * row / 16), np.cos(np.pi * (row + 1) / 16)
    cos_t = c0 + (np.arange(k) + 0.5) / k * (c1 - c0)
    from core.environment import latlong_direction

    X, C = np.meshgrid(x, cos_t)
    dirs = latlong_direction(X.ravel(), C.ravel()) @ m.T
    d_omega = (2 * np.pi / 32) * (c0 - c1)
    irradiance = 1e6 * np.mean(np.maximum(dirs[:, 1], 0)) * d_omega
    for method in ("restir", "tokuyoshi2024"):
        img = render("embree", path, tmp_path / method, method=method, spp=16).rgb.astype(np.float64)
        assert np.all(np.isfinite(img))
        assert img.max() < 10 * ALBEDO / np.pi * irradiance
    ref = render("embree", path, tmp_path / "r2", spp=16)
    rgb = ref.rgb.astype(np.float64)
    floor = rgb[..., 2] > 0
    # 5 standard errors of the floor's mean (the reference's own variances of the pixel means)
    # plus the quadrature's error (64 x 64 midpoints of a smooth cosine: far below 1e-4).
    se = np.sqrt(ref.var[..., 2][floor].mean() / floor.sum())
    want = ALBEDO / np.pi * irradiance
    assert abs(rgb[..., 2][floor].mean() - want) < 5 * se + 1e-4 * want


def test_shaping_on_distant_or_dome_is_ignored_and_recorded_and_strict_refuses(tmp_path):
    st = stage_with(tmp_path)
    sun = UsdLux.DistantLight.Define(st, "/World/Sun")
    UsdLux.ShapingAPI.Apply(sun.GetPrim())
    UsdLux.PortalLight.Define(st, "/World/Portal")
    path = save(st)
    scene = load_scene(path)
    kinds = {a["kind"] for a in scene.approximations}
    assert {"ShapingAPI on a distant or dome light", "PortalLight"} <= kinds
    assert scene.lights[0].shaping is None
    from core.ir import SceneError

    with pytest.raises(SceneError, match="refused by --strict"):
        load_scene(path, strict=True)


def test_dome_orientation_follows_the_schema_on_a_z_up_stage(tmp_path):
    """DomeLight: the top pole is the stage world's +Y whatever its upAxis (on a Z-up stage that
    is the IR's -Z); DomeLight_1 with poleAxis 'scene' turns the pole onto the stage's up axis
    (the IR's +Y). The record's b axis is the pole (docs/interchange.md)."""
    st = minimal_stage(tmp_path / "z.usda", up="Z", resolution=RES)
    UsdLux.DomeLight.Define(st, "/World/Old")
    UsdLux.DomeLight_1.Define(st, "/World/New")
    scene = load_scene(save(st))
    records = {scene.lights[int(r[19])].path: r for r in emitter_records(scene, 0) if r[0] == 7}
    assert np.allclose(records["/World/Old"][7:10], [0, 0, -1], atol=1e-6)
    assert np.allclose(records["/World/New"][7:10], [0, 1, 0], atol=1e-6)


def test_a_dome_texture_in_another_format_is_its_mean_recorded_and_strict_refuses(tmp_path):
    st = stage_with(tmp_path)
    tex = write_sky(tmp_path / "sky.exr")
    dome = UsdLux.DomeLight.Define(st, "/World/Dome")
    dome.CreateTextureFileAttr().Set(Sdf.AssetPath("sky.exr"))
    dome.CreateTextureFormatAttr().Set("mirroredBall")
    path = save(st)
    scene = load_scene(path)
    light = next(l for l in scene.lights if l.type == "dome")
    assert light.texture.shape == (1, 1, 3)
    assert np.allclose(light.texture[0, 0], tex.reshape(-1, 3).mean(axis=0), rtol=1e-5)
    assert "dome texture format" in {a["kind"] for a in scene.approximations}
    from core.ir import SceneError

    with pytest.raises(SceneError, match="inputs:texture:format.*refused by --strict"):
        load_scene(path, strict=True)


def test_the_plan_learns_domes_and_coloured_spots(tmp_path):
    """A dome brings the environment-importance pass; two spots of distinct colours bring the
    colour-leak metric and the methods it calls for, like any two lights."""
    from pipeline.plan import make_plan

    st = stage_with(tmp_path)
    for name, colour, x in (("Red", (1, 0, 0), -0.5), ("Blue", (0, 0, 1), 0.5)):
        s = UsdLux.SphereLight.Define(st, f"/World/{name}")
        s.CreateColorAttr(Gf.Vec3f(*colour))
        s.AddTranslateOp().Set(Gf.Vec3d(x, 1.0, 0))
        UsdLux.ShapingAPI.Apply(s.GetPrim()).CreateShapingConeAngleAttr(30.0)
    plan = make_plan(load_scene(save(st)))
    assert "colour_leak" in plan.names("metrics") and "environment_importance" not in plan.names("passes")
    UsdLux.DomeLight.Define(st, "/World/Dome")
    plan = make_plan(load_scene(save(st)))
    assert "environment_importance" in plan.names("passes")
