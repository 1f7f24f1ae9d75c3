"""What production stages carry and the loader honours exactly: time-sampled light inputs (a
parameter sweep), lights under a PointInstancer, a CylinderLight as an emissive tube."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Gf, UsdGeom, UsdLux
from render_helpers import render_stage
from usd_builders import floor_from_above, minimal_stage, save

from core import interchange
from core.emitters import FIELDS, emitter_records
from pipeline.plan import make_plan
from pipeline.scene_check import check_scene
from pipeline.usd.loader import load_scene

RES = (16, 12)


def swept_stage(tmp_path):
    """The minimal stage's rect light with its intensity swept 1, 4, 9 over three frames."""
    stage = minimal_stage(tmp_path / "sweep.usda", resolution=RES)
    stage.SetStartTimeCode(0), stage.SetEndTimeCode(2)
    intensity = UsdLux.RectLight(stage.GetPrimAtPath("/World/Light")).GetIntensityAttr()
    for t, value in enumerate((1.0, 4.0, 9.0)):
        intensity.Set(value, t)
    return save(stage)


def test_time_sampled_intensity_is_evaluated_per_frame_and_animates_the_scene(tmp_path):
    path = swept_stage(tmp_path)
    scene = check_scene(path)  # the round trip keeps the per-frame radiance
    light = scene.lights[0]
    np.testing.assert_allclose(light.radiance_frames[:, 0], [1.0, 4.0, 9.0])
    lum = [emitter_records(scene, f)[0][FIELDS["radiance"]][0] for f in range(3)]
    np.testing.assert_allclose(lum, [1.0, 4.0, 9.0])
    assert "animated input" not in {a["kind"] for a in scene.approximations}
    plan = make_plan(scene)
    assert "temporal_delay" in plan.names("metrics") and "motion_vectors" in plan.names("passes")
    interchange.write(scene, tmp_path / "ic")
    back = interchange.read(tmp_path / "ic")
    np.testing.assert_array_equal(back.lights[0].radiance_frames, light.radiance_frames)


@pytest.mark.parametrize("backend", ["embree", "vulkan", "mitsuba"])
def test_every_backend_renders_the_intensity_sweep_frame_by_frame(tmp_path, backend):
    """The reference's frames scale as the intensity does: 1 : 4 : 9 (the same samples each
    frame would give exactly that; independent ones within their noise)."""
    means = [
        f.rgb.astype(np.float64).mean()
        for f in render_stage(backend, swept_stage(tmp_path), tmp_path / backend, "reference", frames=3, spp=16)
    ]
    np.testing.assert_allclose(np.array(means) / means[0], [1.0, 4.0, 9.0], rtol=0.1)


def instanced_bulbs(tmp_path, count=10):
    stage = minimal_stage(tmp_path / "bulbs.usda", resolution=RES)
    stage.RemovePrim("/World/Light")
    inst = UsdGeom.PointInstancer.Define(stage, "/World/Bulbs")
    bulb = UsdLux.SphereLight.Define(stage, "/World/Bulbs/Protos/Bulb")
    bulb.GetRadiusAttr().Set(0.05)
    bulb.GetIntensityAttr().Set(20.0)
    inst.GetPrototypesRel().AddTarget(bulb.GetPath())
    inst.GetProtoIndicesAttr().Set([0] * count)
    inst.GetPositionsAttr().Set([Gf.Vec3f(-0.9 + 0.2 * i, 0.5, 0) for i in range(count)])
    return save(stage)


def test_lights_under_a_point_instancer_are_one_light_per_instance(tmp_path):
    scene = check_scene(instanced_bulbs(tmp_path))
    bulbs = [l for l in scene.lights if l.type == "sphere"]
    assert len(bulbs) == 10
    xs = sorted(float(l.to_world[0][0, 3]) for l in bulbs)
    np.testing.assert_allclose(xs, [-0.9 + 0.2 * i for i in range(10)], atol=1e-6)
    assert all(l.to_world[0][1, 3] == pytest.approx(0.5) for l in bulbs)
    assert "point instancer (lights)" in {a["kind"] for a in scene.approximations}


def test_a_cylinder_light_is_an_emissive_tube_of_its_side_area(tmp_path):
    stage = minimal_stage(tmp_path / "tube.usda", resolution=RES)
    stage.RemovePrim("/World/Light")
    tube = UsdLux.CylinderLight.Define(stage, "/World/Tube")
    tube.GetRadiusAttr().Set(0.1)
    tube.GetLengthAttr().Set(1.0)
    tube.GetIntensityAttr().Set(3.0)
    tube.GetNormalizeAttr().Set(True)
    tube.AddTranslateOp().Set(Gf.Vec3d(0, 0.5, 0))
    scene = load_scene(save(stage))
    mesh = [m for m in scene.meshes if m.path == "/World/Tube"][0]
    np.testing.assert_allclose(mesh.emission, [3.0 / (2 * np.pi * 0.1 * 1.0)] * 3)
    records = emitter_records(scene, 0)
    triangles = records[records[:, FIELDS["type"]] == 5]
    # every triangle faces away from the tube's axis (local X): outward emission
    centres = triangles[:, FIELDS["p"]] + (triangles[:, FIELDS["a"]] + triangles[:, FIELDS["b"]]) / 3
    radial = centres - [0, 0.5, 0]
    radial[:, 0] = 0
    assert np.all((triangles[:, FIELDS["n"]] * radial).sum(axis=1) > 0)
    # its side's area is the tessellated cylinder's (inscribed polygon: within 1% at 32 segments)
    assert triangles[:, FIELDS["measure"]].sum() == pytest.approx(2 * np.pi * 0.1, rel=0.01)


@pytest.mark.parametrize("how", ["looks away", "centimetre asset"])
def test_a_camera_that_sees_no_geometry_is_said_by_scenes_check(tmp_path, how, capsys):
    from command_line import run_command

    stage = minimal_stage(tmp_path / "s.usda", resolution=RES)
    cam = UsdGeom.Xformable(stage.GetPrimAtPath("/World/Cam"))
    if how == "looks away":
        cam.AddRotateYOp().Set(180.0)
    else:  # the 2 m floor authored as if in centimetres: 2 cm at 5 m
        UsdGeom.Xformable(stage.GetPrimAtPath("/World/Floor")).AddScaleOp().Set(Gf.Vec3f(0.01, 0.01, 0.01))
    path = save(stage)
    assert run_command("scenes", "check", path) == 0
    assert "camera sees no geometry" in capsys.readouterr().out
    assert run_command("scenes", "check", path, "--strict") == 0  # a note, not an approximation


def test_a_camera_that_sees_the_floor_gets_no_note(tmp_path):
    scene = load_scene(save(minimal_stage(tmp_path / "s.usda", resolution=RES)))
    assert "camera sees no geometry" not in {a["kind"] for a in scene.approximations}


def lit_floor_stage(tmp_path, name="cam.usda"):
    """The 2 x 2 floor from 2.2 m above, under a radius-0 sphere light (no noise)."""
    stage = floor_from_above(tmp_path / name, RES)
    bulb = UsdLux.SphereLight.Define(stage, "/World/Bulb")
    bulb.CreateRadiusAttr(0.0)
    bulb.CreateIntensityAttr(2.0)
    bulb.AddTranslateOp().Set(Gf.Vec3d(0.2, 1.0, -0.1))
    return stage


def point_lit_floor(scene, frame: int) -> np.ndarray:
    """albedo / pi * I cos / d^2 at each pixel's floor point, through pipeline/camera_rays.py."""
    from pipeline.camera_rays import primary_ray

    want = np.zeros((RES[1], RES[0], 3))
    light = np.array([0.2, 1.0, -0.1])
    for py in range(RES[1]):
        for px in range(RES[0]):
            o, d = primary_ray(scene, frame, px, py)
            x = o + (-o[1] / d[1]) * d
            if d[1] >= 0 or abs(x[0]) > 1 or abs(x[2]) > 1:
                continue
            w = light - x
            dist = np.linalg.norm(w)
            want[py, px] = 0.18 / np.pi * 2.0 * (w[1] / dist) / dist**2
    return want


def test_aperture_offsets_and_a_zoom_are_the_cameras_lens_per_frame(tmp_path):
    stage = lit_floor_stage(tmp_path)
    stage.SetStartTimeCode(0), stage.SetEndTimeCode(1)
    cam = UsdGeom.Camera(stage.GetPrimAtPath("/World/Cam"))
    cam.GetFocalLengthAttr().Set(20.0, 0)
    cam.GetFocalLengthAttr().Set(35.0, 1)
    aperture = cam.GetHorizontalApertureAttr().Get()
    cam.GetHorizontalApertureOffsetAttr().Set(0.77 * aperture)  # the 77% shift
    cam.GetVerticalApertureOffsetAttr().Set(-2.0)
    scene = check_scene(save(stage))
    vertical = cam.GetVerticalApertureAttr().Get()
    np.testing.assert_allclose(scene.camera.lens[:, 0], [vertical / 2 / 20.0, vertical / 2 / 35.0])
    np.testing.assert_allclose(scene.camera.lens[:, 1], 2 * 0.77, rtol=1e-6)
    np.testing.assert_allclose(scene.camera.lens[:, 2], 2 * -2.0 / vertical, rtol=1e-6)
    assert not {"animated input", "aperture offset"} & {a["kind"] for a in scene.approximations}


@pytest.mark.parametrize("backend", ["embree", "vulkan", "mitsuba"])
def test_every_backend_renders_an_offset_zooming_camera_as_the_ray_definition_says(tmp_path, backend):
    """A shifted lens (a quarter of the aperture sideways) that zooms between two frames: each frame of
    the noise-free reference equals the closed form along pipeline/camera_rays.py's rays."""
    stage = lit_floor_stage(tmp_path)
    stage.SetStartTimeCode(0), stage.SetEndTimeCode(1)
    cam = UsdGeom.Camera(stage.GetPrimAtPath("/World/Cam"))
    cam.GetFocalLengthAttr().Set(14.0, 0)
    cam.GetFocalLengthAttr().Set(20.0, 1)
    cam.GetHorizontalApertureOffsetAttr().Set(0.25 * cam.GetHorizontalApertureAttr().Get())
    cam.GetVerticalApertureOffsetAttr().Set(1.5)
    path = save(stage)
    scene = load_scene(path)
    frames = [
        f.rgb.astype(np.float64) for f in render_stage(backend, path, tmp_path / backend, "reference", frames=2, spp=4)
    ]
    for f, got in enumerate(frames):
        want = point_lit_floor(scene, f)
        assert 0.2 < (want[..., 0] > 0).mean() < 0.95  # the shift shows the floor's edge
        np.testing.assert_allclose(got, want, rtol=2e-3, atol=1e-6)


def test_the_render_product_names_the_camera_and_resolution(tmp_path):
    """UsdRender: the first product's camera and resolution override the Settings'; a second
    product is recorded (only the first is rendered)."""
    from pxr import UsdRender

    stage = minimal_stage(tmp_path / "product.usda", resolution=(64, 32))
    side = UsdGeom.Camera.Define(stage, "/World/SideCam")
    side.GetFocalLengthAttr().Set(20.0), side.GetVerticalApertureAttr().Set(20.0)
    side.GetHorizontalApertureAttr().Set(40.0)
    side.AddTranslateOp().Set(Gf.Vec3d(3, 1, 3))
    settings = UsdRender.Settings(stage.GetPrimAtPath("/Render/Settings"))
    settings.GetCameraRel().SetTargets(["/World/Cam"])
    for name, res in (("Beauty", (48, 24)), ("Extra", (16, 8))):
        product = UsdRender.Product.Define(stage, f"/Render/{name}")
        product.GetCameraRel().SetTargets(["/World/SideCam"])
        product.GetResolutionAttr().Set(Gf.Vec2i(*res))
        settings.GetProductsRel().AddTarget(product.GetPath())
    scene = load_scene(save(stage))
    assert scene.camera.path == "/World/SideCam" and scene.resolution == (48, 24)
    assert "render products" in {a["kind"] for a in scene.approximations}


@pytest.mark.parametrize("backend", ["embree", "vulkan", "mitsuba"])
def test_every_backend_renders_an_orthographic_camera_as_the_ray_definition_says(tmp_path, backend):
    """Parallel rays from the view window (its apertures in tenths of a scene unit), shifted by
    an aperture offset: the noise-free reference equals the closed form along
    pipeline/camera_rays.py's rays, and ReSTIR's frames with temporal reuse stay finite."""
    stage = lit_floor_stage(tmp_path, "ortho.usda")
    cam = UsdGeom.Camera(stage.GetPrimAtPath("/World/Cam"))
    cam.GetProjectionAttr().Set("orthographic")
    cam.GetVerticalApertureAttr().Set(18.0)  # a window 1.8 m high
    cam.GetHorizontalApertureAttr().Set(18.0 * RES[0] / RES[1])
    cam.GetHorizontalApertureOffsetAttr().Set(3.0)
    path = save(stage)
    scene = load_scene(path)
    assert scene.camera.orthographic and scene.camera.tan_half_fov_y == pytest.approx(0.9)
    got = render_stage(backend, path, tmp_path / backend, "reference", frames=1, spp=4)[0].rgb.astype(np.float64)
    want = point_lit_floor(scene, 0)
    assert 0.3 < (want[..., 0] > 0).mean() < 0.99
    np.testing.assert_allclose(got, want, rtol=2e-3, atol=1e-6)
    last = render_stage(backend, path, tmp_path / f"{backend}-r", "restir", frames=3, spp=1)[-1].rgb.astype(np.float64)
    np.testing.assert_allclose(last, want, rtol=2e-3, atol=1e-6)  # one point light: exact, reused or not


def test_an_unreadable_texture_is_said_once_in_our_words(tmp_path):
    """A texture file OpenImageIO cannot open (a stub, as assets ship them) is one recorded
    approximation; OpenImageIO's own "pending error" blocks are not printed."""
    import subprocess
    import sys

    from pxr import Sdf, UsdShade
    from usd_builders import bind_preview_surface

    stage = minimal_stage(tmp_path / "stub.usda", resolution=RES)
    shader = bind_preview_surface(stage, "/World/Floor")
    tex = UsdShade.Shader.Define(stage, "/World/Looks/M/Tex")
    tex.CreateIdAttr("UsdUVTexture")
    (tmp_path / "stub.png").write_bytes(b"not a png")
    tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(Sdf.AssetPath("stub.png"))
    shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(
        tex.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
    )
    UsdLux.RectLight(stage.GetPrimAtPath("/World/Light")).CreateTextureFileAttr().Set(Sdf.AssetPath("stub.png"))
    path = save(stage)
    out = subprocess.run(
        [sys.executable, "-m", "pipeline.cli", "scenes", "check", path], capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert "missing texture" in out.stdout and "missing light texture" in out.stdout
    assert "pending error" not in out.stderr + out.stdout and "geterror" not in out.stderr + out.stdout


@pytest.mark.parametrize("backend", ["embree", "vulkan", "mitsuba"])
def test_a_time_sampled_light_size_is_evaluated_per_frame(tmp_path, backend):
    """A rect light whose width doubles between two frames: each frame's record has that
    frame's area (power doubles; normalized, the radiance halves instead), and every backend's
    second frame is about twice as bright (a 2 m drop: the irradiance scales with the area)."""
    stage = minimal_stage(tmp_path / "grow.usda", resolution=RES)
    stage.SetStartTimeCode(0), stage.SetEndTimeCode(1)
    rect = UsdLux.RectLight(stage.GetPrimAtPath("/World/Light"))
    rect.GetWidthAttr().Set(0.5, 0)
    rect.GetWidthAttr().Set(1.0, 1)
    rect.GetHeightAttr().Set(0.5)
    path = save(stage)
    scene = check_scene(path)
    light = scene.lights[0]
    np.testing.assert_allclose(light.shape_frames[:, 0], [0.5, 1.0])
    assert "animated input" not in {a["kind"] for a in scene.approximations}
    records = [emitter_records(scene, f)[0] for f in range(2)]
    assert records[1][FIELDS["measure"]] == pytest.approx(2 * records[0][FIELDS["measure"]])
    assert records[1][FIELDS["power"]] == pytest.approx(2 * records[0][FIELDS["power"]], rel=1e-6)
    rect.GetNormalizeAttr().Set(True)
    normalized = load_scene(save(stage)).lights[0]
    np.testing.assert_allclose(normalized.radiance_frames[:, 0], [1 / 0.25, 1 / 0.5])
    rect.GetNormalizeAttr().Set(False)
    save(stage)
    frames = [
        f.rgb.astype(np.float64)[..., 1]
        for f in render_stage(backend, path, tmp_path / backend, "reference", frames=2, spp=64)
    ]
    ratio = frames[1].sum() / frames[0].sum()
    assert 1.8 < ratio < 2.05, ratio
