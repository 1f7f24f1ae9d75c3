"""The render camera: UsdRender.Settings `camera`, aspectRatioConformPolicy, pixelAspectRatio."""

import pytest
from pxr import Gf, UsdGeom, UsdRender
from usd_builders import minimal_stage, save

from core.ir import SceneError
from pipeline.usd.loader import load_scene

FOCAL = 20.0


def _stage(tmp_path, policy=None, horizontal=40.0, vertical=20.0, pixel_aspect=None):
    """A 160x120 image (aspect 4/3) through a 2:1 aperture: the image is narrower."""
    stage = minimal_stage(tmp_path / "s.usda")
    cam = UsdGeom.Camera(stage.GetPrimAtPath("/World/Cam"))
    cam.GetHorizontalApertureAttr().Set(horizontal)
    cam.GetVerticalApertureAttr().Set(vertical)
    settings = UsdRender.Settings(stage.GetPrimAtPath("/Render/Settings"))
    if policy:
        settings.GetAspectRatioConformPolicyAttr().Set(policy)
    if pixel_aspect:
        settings.GetPixelAspectRatioAttr().Set(pixel_aspect)
    return stage


@pytest.mark.parametrize(
    "policy, vertical",
    [
        ("expandAperture", 40.0 * 3 / 4),  # narrower image: the vertical aperture grows
        (None, 40.0 * 3 / 4),  # expandAperture is the fallback
        ("cropAperture", 20.0),  # narrower image: the horizontal is cropped
        ("adjustApertureWidth", 20.0),
        ("adjustApertureHeight", 40.0 * 3 / 4),
    ],
)
def test_conform_policy_sets_the_vertical_field_of_view(tmp_path, policy, vertical):
    scene = load_scene(save(_stage(tmp_path, policy)))
    assert scene.camera.tan_half_fov_y == pytest.approx(vertical / 2 / FOCAL)
    assert scene.approximations == []


def test_wider_image_expands_horizontally(tmp_path):
    scene = load_scene(save(_stage(tmp_path, "expandAperture", horizontal=20.0, vertical=20.0)))
    assert scene.camera.tan_half_fov_y == pytest.approx(20.0 / 2 / FOCAL)
    scene = load_scene(save(_stage(tmp_path, "cropAperture", horizontal=20.0, vertical=20.0)))
    assert scene.camera.tan_half_fov_y == pytest.approx(20.0 * 3 / 4 / 2 / FOCAL)


def test_non_square_pixels_recorded(tmp_path):
    path = save(_stage(tmp_path, "adjustPixelAspectRatio", pixel_aspect=2.0))
    kinds = {a["kind"] for a in load_scene(path).approximations}
    assert {"pixel aspect ratio", "conform policy"} <= kinds
    with pytest.raises(SceneError, match="/Render/Settings.pixelAspectRatio: approximated"):
        load_scene(path, strict=True)


def test_render_settings_camera_relationship_picks_the_camera(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda")
    second = UsdGeom.Camera.Define(stage, "/World/Second")
    second.GetHorizontalApertureAttr().Set(20.0 * 4 / 3)
    second.AddTranslateOp().Set(Gf.Vec3d(7, 0, 0))
    UsdRender.Settings(stage.GetPrimAtPath("/Render/Settings")).GetCameraRel().SetTargets([second.GetPath()])
    scene = load_scene(save(stage))
    assert scene.camera.path == "/World/Second" and scene.camera.to_world[0][0, 3] == 7
    assert load_scene(save(stage), camera="/World/Cam").camera.path == "/World/Cam"
