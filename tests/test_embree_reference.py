"""The Embree reference against a closed form: a Lambertian floor under a rect light, no
occluder, several placements (the polygon form factor), to 0.5% in the mean and per block."""
from __future__ import annotations

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdRender, UsdShade

from pipeline.camera_rays import primary_ray
from pipeline.emitters import emitter_records
from pipeline.metrics.ztest import block_ztest
from pipeline.usd_loader import load_scene

from closed_form import polygon_irradiance
from render_helpers import render
from pipeline.metrics.images import read_exr

ALBEDO = 0.5
RES = (64, 64)


def floor_under_rect(path, height, offset, size, tilt_deg):
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    cam = UsdGeom.Camera.Define(stage, "/World/Camera")
    cam.GetFocalLengthAttr().Set(18.0)
    cam.GetHorizontalApertureAttr().Set(20.0)
    cam.GetVerticalApertureAttr().Set(20.0)
    cam.AddTranslateOp().Set(Gf.Vec3d(0, 4, 0))
    cam.AddRotateXOp().Set(-90.0)            # look straight down at the floor
    floor = UsdGeom.Mesh.Define(stage, "/World/Floor")
    floor.GetPointsAttr().Set([(-4, 0, 4), (4, 0, 4), (4, 0, -4), (-4, 0, -4)])
    floor.GetFaceVertexCountsAttr().Set([4])
    floor.GetFaceVertexIndicesAttr().Set([0, 1, 2, 3])
    floor.GetSubdivisionSchemeAttr().Set("none")
    mat = UsdShade.Material.Define(stage, "/World/Looks/Grey")
    shader = UsdShade.Shader.Define(stage, "/World/Looks/Grey/Surface")
    shader.CreateIdAttr("UsdPreviewSurface")
    shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(ALBEDO, ALBEDO, ALBEDO))
    mat.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
    UsdShade.MaterialBindingAPI.Apply(floor.GetPrim()).Bind(mat)
    light = UsdLux.RectLight.Define(stage, "/World/Light")
    light.GetWidthAttr().Set(size[0])
    light.GetHeightAttr().Set(size[1])
    light.GetIntensityAttr().Set(10.0)
    light.AddTranslateOp().Set(Gf.Vec3d(offset, height, 0))
    light.AddRotateXOp().Set(-90.0 + tilt_deg)
    UsdRender.Settings.Define(stage, "/Render/Settings").GetResolutionAttr().Set(Gf.Vec2i(*RES))
    stage.GetRootLayer().Save()
    return path


PLACEMENTS = {
    "centred_high": dict(height=1.5, offset=0.0, size=(1.0, 1.0), tilt_deg=0.0),
    "offset_low_long": dict(height=0.6, offset=0.8, size=(0.5, 2.0), tilt_deg=0.0),
    "tilted": dict(height=1.0, offset=-0.5, size=(1.2, 0.8), tilt_deg=25.0),
}


def expected_image(scene) -> np.ndarray:
    rec = emitter_records(scene, 0)[0].astype(np.float64)
    p, a, b, n_light, L = rec[1:4], rec[4:7], rec[7:10], rec[10:13], rec[13]
    quad = np.array([p, p + a, p + a + b, p + b])
    w, h = scene.resolution
    xs = []
    for py in range(h):
        for px in range(w):
            o, d = primary_ray(scene, 0, px, py)
            xs.append(o + d * (-o[1] / d[1]))          # hit on the floor plane y = 0
    xs = np.array(xs)
    E = polygon_irradiance(xs, np.array([0.0, 1.0, 0.0]), quad, L)
    E[(xs - p) @ n_light <= 0] = 0.0        # behind a one-sided emitter's plane: no light
    return (ALBEDO / np.pi * E).reshape(h, w)


@pytest.mark.parametrize("name", sorted(PLACEMENTS))
def test_reference_matches_polygon_form_factor(tmp_path, name):
    path = floor_under_rect(tmp_path / f"{name}.usda", **PLACEMENTS[name])
    scene = load_scene(path)
    expected = expected_image(scene)
    result = render(tmp_path / "out", str(path), "reference", spp=1024)
    frame = read_exr(result.frames[0])
    got = frame.rgb[..., 0].astype(np.float64)
    # The mean over the image to 0.5%, as the issue asks; the light is white so R = G = B.
    assert abs(got.mean() / expected.mean() - 1) < 0.005
    assert np.allclose(frame.rgb[..., 0], frame.rgb[..., 1]) and np.allclose(frame.rgb[..., 0], frame.rgb[..., 2])
    # Per block, within the reference's own noise (its var channel) at a Sidak-corrected 1% level.
    z = block_ztest(got[None], expected, frame.var[..., 0], block=8, alpha=0.01)
    # One render: the spread term is absent, so the variance is the reference's alone.
    assert z.passed_fraction == 1.0, f"worst |z| {z.worst:.2f} > {z.threshold:.2f}"
