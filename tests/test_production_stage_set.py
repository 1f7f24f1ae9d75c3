"""One stage of the production content the loader meets in the wild, authored here: a Z-up
centimetre asset, an offset camera, a light-linked rig (honoured exactly), spot lights with a light filter, an
animated-intensity light, instanced lights and a cylinder light. It renders on the three
backends with every approximation listed (render.json), their images agree, and --strict
refuses it by name."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdRender
from render_helpers import render_stage

from core.ir import SceneError
from pipeline.usd.loader import load_scene

RES = (24, 16)
EXPECTED = {
    "light filter",
    "cylinder light tessellated",
    "point instancer (lights)",
}


def _quad(stage, path, half, z=0.0):
    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.GetPointsAttr().Set([(-half, -half, z), (half, -half, z), (half, half, z), (-half, half, z)])
    mesh.GetFaceVertexCountsAttr().Set([4])
    mesh.GetFaceVertexIndicesAttr().Set([0, 1, 2, 3])
    mesh.GetSubdivisionSchemeAttr().Set("none")
    return mesh


def production_stage(path: Path) -> str:
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, 0.01)  # centimetres, as Maya and Houdini export
    stage.SetStartTimeCode(1), stage.SetEndTimeCode(2)
    UsdGeom.Xform.Define(stage, "/World")
    _quad(stage, "/World/Ground", 200.0)
    box = UsdGeom.Cube.Define(stage, "/World/Box")
    box.GetSizeAttr().Set(40.0)
    box.AddTranslateOp().Set(Gf.Vec3d(30, 0, 20))
    cam = UsdGeom.Camera.Define(stage, "/World/Cam")
    cam.GetFocalLengthAttr().Set(18.0)
    cam.GetVerticalApertureAttr().Set(16.0)
    cam.GetHorizontalApertureAttr().Set(24.0)
    cam.GetHorizontalApertureOffsetAttr().Set(3.0)  # a shifted lens
    cam.GetClippingRangeAttr().Set(Gf.Vec2f(1, 10000))
    cam.AddTranslateOp().Set(Gf.Vec3d(0, -20, 500))  # looking down -Z (the stage's down)
    key = UsdLux.RectLight.Define(stage, "/World/Rig/Key")  # linked to the box only
    key.GetWidthAttr().Set(60.0), key.GetHeightAttr().Set(60.0), key.GetIntensityAttr().Set(30.0)
    key.AddTranslateOp().Set(Gf.Vec3d(-50, 0, 200))
    link = UsdLux.LightAPI(key).GetLightLinkCollectionAPI()
    link.GetIncludeRootAttr().Set(False)
    link.GetIncludesRel().AddTarget("/World/Box")
    spot = UsdLux.SphereLight.Define(stage, "/World/Rig/Spot")  # a spot with a gobo
    spot.GetRadiusAttr().Set(5.0), spot.GetIntensityAttr().Set(400.0)
    spot.AddTranslateOp().Set(Gf.Vec3d(60, 40, 150))
    UsdLux.ShapingAPI.Apply(spot.GetPrim()).CreateShapingConeAngleAttr(40.0)
    UsdLux.LightFilter.Define(stage, "/World/Rig/Gobo")
    spot.GetFiltersRel().AddTarget("/World/Rig/Gobo")
    flicker = UsdLux.SphereLight.Define(stage, "/World/Rig/Flicker")  # animated intensity
    flicker.GetRadiusAttr().Set(3.0)
    flicker.GetIntensityAttr().Set(100.0, 1)
    flicker.GetIntensityAttr().Set(300.0, 2)
    flicker.AddTranslateOp().Set(Gf.Vec3d(-60, -50, 60))
    bulbs = UsdGeom.PointInstancer.Define(stage, "/World/Bulbs")  # instanced lights
    bulb = UsdLux.SphereLight.Define(stage, "/World/Bulbs/Protos/Bulb")
    bulb.GetRadiusAttr().Set(2.0), bulb.GetIntensityAttr().Set(200.0)
    bulbs.GetPrototypesRel().AddTarget(bulb.GetPath())
    bulbs.GetProtoIndicesAttr().Set([0] * 4)
    bulbs.GetPositionsAttr().Set([Gf.Vec3f(-90 + 60 * i, 80, 40) for i in range(4)])
    tube = UsdLux.CylinderLight.Define(stage, "/World/Rig/Tube")
    tube.GetRadiusAttr().Set(2.0), tube.GetLengthAttr().Set(80.0), tube.GetIntensityAttr().Set(50.0)
    tube.AddTranslateOp().Set(Gf.Vec3d(0, -90, 60))
    settings = UsdRender.Settings.Define(stage, "/Render/Settings")
    settings.GetResolutionAttr().Set(Gf.Vec2i(*RES))
    settings.GetCameraRel().SetTargets([Sdf.Path("/World/Cam")])
    stage.GetRootLayer().Save()
    return str(path)


@pytest.fixture(scope="module")
def stage_path(tmp_path_factory):
    return production_stage(tmp_path_factory.mktemp("production") / "production.usda")


def test_the_stage_loads_with_every_approximation_listed_and_strict_refuses_it(stage_path):
    scene = load_scene(stage_path)
    kinds = {a["kind"] for a in scene.approximations}
    assert EXPECTED <= kinds, kinds
    assert scene.camera.lens is not None and scene.camera.lens[0, 1] > 0  # the offset is honoured
    assert any(l.radiance_frames is not None for l in scene.lights)  # the flicker, per frame
    assert sum(1 for l in scene.lights if "#" in l.path) == 4  # one light per instance
    key = next(l for l in scene.lights if l.path == "/World/Rig/Key")
    assert key.light_link == ["/World/Box"]  # linked, exactly
    with pytest.raises(SceneError) as info:
        load_scene(stage_path, strict=True)
    assert "--strict" in str(info.value) and str(info.value).startswith("/World/")


@pytest.fixture(scope="module")
def renders(stage_path, tmp_path_factory):
    out = tmp_path_factory.mktemp("production-renders")
    made = {}
    for backend in ("embree", "vulkan", "mitsuba"):
        frames = render_stage(backend, stage_path, out / backend, "reference", frames=2, spp=32, seed=1)
        made[backend] = (frames, json.loads((out / backend / "render.json").read_text()))
    return made


@pytest.mark.parametrize("backend", ["embree", "vulkan", "mitsuba"])
def test_every_backend_renders_it_with_the_approximations_in_render_json(renders, backend):
    frames, record = renders[backend]
    assert EXPECTED <= {a["kind"] for a in record["approximations"]}
    for img in frames:
        rgb = img.rgb.astype(np.float64)
        assert np.all(np.isfinite(rgb)) and rgb.mean() > 0


@pytest.mark.parametrize("backend", ["vulkan", "mitsuba"])
def test_the_backends_agree_on_it_within_their_noise(renders, backend):
    """Each frame's mean against Embree's: within 5 combined standard errors (the reference's
    per-pixel variance images)."""
    for mine, theirs in zip(renders[backend][0], renders["embree"][0]):
        a, b = mine.rgb.astype(np.float64)[..., 1], theirs.rgb.astype(np.float64)[..., 1]
        se = np.sqrt(mine.var[..., 1].sum() + theirs.var[..., 1].sum()) / a.size
        assert abs(a.mean() - b.mean()) < 5 * se + 1e-3 * b.mean(), (a.mean(), b.mean(), se)
