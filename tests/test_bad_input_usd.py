"""Broken USD files, authored in tmp_path: each gives a SceneError naming the prim and attribute."""

import math
from pathlib import Path

import pytest
from pxr import Gf, Sdf, UsdGeom, UsdLux, UsdShade
from usd_builders import bind_preview_surface, minimal_stage, save

from core.ir import SceneError
from pipeline.plan import make_plan
from pipeline.usd.loader import load_scene

CORNELL = Path(__file__).resolve().parent.parent / "scenes" / "usd" / "cornell.usda"


def _rect(stage):
    return UsdLux.RectLight(stage.GetPrimAtPath("/World/Light"))


def nan_intensity(stage):
    _rect(stage).GetIntensityAttr().Set(math.nan)
    return "/World/Light", "inputs:intensity"


def negative_intensity(stage):
    _rect(stage).GetIntensityAttr().Set(-1.0)
    return "/World/Light", "inputs:intensity"


def nan_exposure(stage):
    _rect(stage).GetExposureAttr().Set(math.nan)
    return "/World/Light", "inputs:exposure"


def negative_colour(stage):
    _rect(stage).GetColorAttr().Set(Gf.Vec3f(1, -0.5, 1))
    return "/World/Light", "inputs:color"


def zero_area_rect(stage):
    _rect(stage).GetWidthAttr().Set(0.0)
    return "/World/Light", "inputs:width"


def zero_scale_rect(stage):
    _rect(stage).AddScaleOp().Set(Gf.Vec3f(1, 0, 1))
    return "/World/Light", "xformOp"


def dome_missing_texture(stage):
    UsdLux.DomeLight.Define(stage, "/World/Sky").CreateTextureFileAttr().Set(Sdf.AssetPath("no_such_sky.exr"))
    return "/World/Sky", "missing dome texture"


def cylinder_light(stage):
    UsdLux.CylinderLight.Define(stage, "/World/Tube")
    return "/World/Tube", "cylinder light tessellated"


def light_filter_prim(stage):
    UsdLux.LightFilter.Define(stage, "/World/Gobo")
    return "/World/Gobo", "light filter"


def light_filter_rel(stage):
    UsdLux.LightFilter.Define(stage, "/Filters/Gobo")
    stage.GetPrimAtPath("/Filters").SetActive(True)
    _rect(stage).GetFiltersRel().AddTarget("/Filters/Gobo")
    stage.RemovePrim("/Filters")  # the relationship alone is enough
    return "/World/Light", "light filter"


def animated_cone_angle(stage):
    """A time-sampled shaping input: the IR's shaping holds one cone."""
    stage.SetStartTimeCode(0), stage.SetEndTimeCode(1)
    api = UsdLux.ShapingAPI.Apply(stage.GetPrimAtPath("/World/Light"))
    api.CreateShapingConeAngleAttr().Set(30.0, 0)
    api.GetShapingConeAngleAttr().Set(60.0, 1)
    return "/World/Light", "animated input"


def shadow_linked(stage):
    UsdLux.LightAPI(_rect(stage)).GetShadowLinkCollectionAPI().GetExcludesRel().AddTarget("/World/Floor")
    return "/World/Light", "shadow linking"


def animated_material_input(stage):
    shader = bind_preview_surface(stage, "/World/Floor", diffuse=(0.5, 0.5, 0.5))
    shader.GetInput("diffuseColor").Set(Gf.Vec3f(0.5, 0.5, 0.5), 0)
    shader.GetInput("diffuseColor").Set(Gf.Vec3f(0.2, 0.2, 0.2), 1)
    stage.SetStartTimeCode(0), stage.SetEndTimeCode(1)
    return "/World/Looks/M/Surface", "animated input"


def textured_rect_light(stage):
    import numpy as np
    import OpenImageIO as oiio

    file = Path(stage.GetRootLayer().realPath).with_suffix(".png")
    oiio.ImageBuf(np.full((4, 4, 3), 0.5, np.float32)).write(str(file))
    _rect(stage).CreateTextureFileAttr().Set(Sdf.AssetPath(file.name))
    return "/World/Light", "textured area light"


def rect_light_texture_missing(stage):
    _rect(stage).CreateTextureFileAttr().Set(Sdf.AssetPath("no_such_gobo.png"))
    return "/World/Light", "missing light texture"


def stretched_sphere_light(stage):
    sphere = UsdLux.SphereLight.Define(stage, "/World/Bulb")
    sphere.AddTranslateOp().Set(Gf.Vec3d(0, 1, 0))
    sphere.AddScaleOp().Set(Gf.Vec3f(2, 1, 1))
    return "/World/Bulb", "ellipsoidal sphere light"


def diffuse_multiplier(stage):
    _rect(stage).GetDiffuseAttr().Set(0.5)
    return "/World/Light", "diffuse multiplier"


def x_up_stage(stage):
    stage.SetMetadata("upAxis", "X")
    return stage.GetRootLayer().realPath, "upAxis X"


def depth_of_field(stage):
    UsdGeom.Camera(stage.GetPrimAtPath("/World/Cam")).GetFStopAttr().Set(2.8)
    return "/World/Cam", "depth of field"


def shutter_interval(stage):
    UsdGeom.Camera(stage.GetPrimAtPath("/World/Cam")).GetShutterCloseAttr().Set(0.5)
    return "/World/Cam", "motion blur"


def stereo_camera(stage):
    UsdGeom.Camera(stage.GetPrimAtPath("/World/Cam")).GetStereoRoleAttr().Set("left")
    return "/World/Cam", "stereo role"


def non_planar_quad(stage):
    UsdGeom.Mesh(stage.GetPrimAtPath("/World/Floor")).GetPointsAttr().Set(
        [(-1, 0, 1), (1, 0, 1), (1, 0.5, -1), (-1, 0, -1)]
    )
    return "/World/Floor", "non-planar polygons"


def nan_points(stage):
    UsdGeom.Mesh(stage.GetPrimAtPath("/World/Floor")).GetPointsAttr().Set(
        [(-1, 0, 1), (1, 0, math.nan), (1, 0, -1), (-1, 0, -1)]
    )
    return "/World/Floor", "points"


def index_out_of_range(stage):
    UsdGeom.Mesh(stage.GetPrimAtPath("/World/Floor")).GetFaceVertexIndicesAttr().Set([0, 1, 2, 7])
    return "/World/Floor", "faceVertexIndices"


def two_vertex_face(stage):
    m = UsdGeom.Mesh(stage.GetPrimAtPath("/World/Floor"))
    m.GetFaceVertexCountsAttr().Set([2, 2])
    return "/World/Floor", "faceVertexCounts"


def sphere_gprim(stage):
    UsdGeom.Sphere.Define(stage, "/World/Ball")
    return "/World/Ball", "implicit surface tessellated"


def hair_curves(stage):
    curves = UsdGeom.BasisCurves.Define(stage, "/World/Hair")
    curves.GetPointsAttr().Set([(0, 0, 0), (0, 1, 0), (0, 2, 0), (0, 3, 0)])
    curves.GetCurveVertexCountsAttr().Set([4])
    return "/World/Hair", "unsupported: BasisCurves"


def texture_diffuse(stage):
    shader = bind_preview_surface(stage, "/World/Floor")
    tex = UsdShade.Shader.Define(stage, "/World/Looks/M/Tex")
    tex.CreateIdAttr("UsdUVTexture")
    out = tex.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
    shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(out)
    return "/World/Looks/M/Tex", "missing texture"


def nan_diffuse(stage):
    bind_preview_surface(stage, "/World/Floor", diffuse=(0.5, math.nan, 0.5))
    return "/World/Looks/M/Surface", "inputs:diffuseColor"


def bad_vpl(stage):
    stage.GetRootLayer().customLayerData = {"visreuse": {"vpl": {"count": 0, "clamp": 1.0}}}
    return stage.GetRootLayer().realPath, "customLayerData.visreuse.vpl"


def animated_point_count(stage):
    """Time-sampled points deform the mesh per frame, but a count that changes cannot."""
    stage.SetStartTimeCode(0), stage.SetEndTimeCode(1)
    attr = UsdGeom.Mesh(stage.GetPrimAtPath("/World/Floor")).GetPointsAttr()
    attr.Set([(-1, 0, 1), (1, 0, 1), (1, 0, -1), (-1, 0, -1)], 0)
    attr.Set([(-2, 0, 1), (1, 0, 1), (1, 0, -1), (-1, 0, -1), (0, 0, 0)], 1)
    return "/World/Floor", "time-sampled point count"


def animated_display_colour(stage):
    pv = UsdGeom.Mesh(stage.GetPrimAtPath("/World/Floor")).GetDisplayColorPrimvar()
    pv.Set([(1, 0, 0)], 0)
    pv.Set([(0, 1, 0)], 1)
    return "/World/Floor", "time-sampled geometry"


def unlit(stage):
    stage.RemovePrim("/World/Light")
    return stage.GetRootLayer().realPath, "visreuse scenes shot"


def subset_out_of_range(stage):
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/World/Floor"))
    UsdGeom.Subset.CreateGeomSubset(mesh, "Part", "face", [0, 3], "materialBind")
    return "/World/Floor/Part", "indices"


def display_colour_too_short(stage):
    pv = UsdGeom.Mesh(stage.GetPrimAtPath("/World/Floor")).GetDisplayColorPrimvar()
    pv.Set([(1, 0, 0), (0, 1, 0)])
    pv.SetInterpolation("vertex")
    return "/World/Floor", "primvars:displayColor"


CASES = [
    nan_intensity,
    negative_intensity,
    nan_exposure,
    negative_colour,
    zero_area_rect,
    zero_scale_rect,
    nan_points,
    index_out_of_range,
    two_vertex_face,
    nan_diffuse,
    bad_vpl,
    unlit,
    subset_out_of_range,
    display_colour_too_short,
]
# Valid features rendered approximately: recorded by kind, refused by --strict.
APPROXIMATED = [
    cylinder_light,
    light_filter_prim,
    light_filter_rel,
    dome_missing_texture,
    animated_cone_angle,
    animated_material_input,
    shadow_linked,
    textured_rect_light,
    rect_light_texture_missing,
    stretched_sphere_light,
    diffuse_multiplier,
    x_up_stage,
    depth_of_field,
    shutter_interval,
    stereo_camera,
    non_planar_quad,
    sphere_gprim,
    hair_curves,
    texture_diffuse,
    animated_point_count,
    animated_display_colour,
]


@pytest.mark.parametrize("mutate", CASES, ids=lambda f: f.__name__)
def test_bad_stage_names_prim_and_attribute(tmp_path, mutate):
    stage = minimal_stage(tmp_path / f"{mutate.__name__}.usda")
    prim, attribute = mutate(stage)
    path = save(stage)
    with pytest.raises(SceneError) as info:
        load_scene(path)
    message = str(info.value)
    assert prim in message and attribute in message, message


@pytest.mark.parametrize("mutate", APPROXIMATED, ids=lambda f: f.__name__)
def test_approximation_recorded_and_refused_by_strict(tmp_path, mutate):
    stage = minimal_stage(tmp_path / f"{mutate.__name__}.usda")
    prim, kind = mutate(stage)
    path = save(stage)
    records = {a["kind"]: a for a in load_scene(path).approximations}
    assert kind in records and prim in records[kind]["prims"], records
    with pytest.raises(SceneError) as info:
        load_scene(path, strict=True)
    message = str(info.value)
    assert message.startswith(prim) and "approximated" in message and "--strict" in message, message


def test_no_camera(tmp_path):
    path = save(minimal_stage(tmp_path / "nocam.usda", camera=False))
    with pytest.raises(SceneError, match="no UsdGeom.Camera") as info:
        load_scene(path)
    assert path in str(info.value)


def test_missing_camera_path(tmp_path):
    path = save(minimal_stage(tmp_path / "s.usda"))
    with pytest.raises(SceneError, match="/World/Nope"):
        load_scene(path, camera="/World/Nope")


def test_malformed_text(tmp_path):
    path = tmp_path / "malformed.usda"
    path.write_text('#usda 1.0\n(\n    upAxis = "Y"\ndef Xform "World" {\n')
    with pytest.raises(SceneError, match="cannot open stage") as info:
        load_scene(path)
    assert str(path) in str(info.value)


def test_truncated_file(tmp_path):
    path = tmp_path / "truncated.usda"
    text = CORNELL.read_text()
    path.write_text(text[: len(text) // 2])
    with pytest.raises(SceneError) as info:
        load_scene(path)
    assert str(path) in str(info.value)


def test_missing_file(tmp_path):
    with pytest.raises(SceneError, match="no such file"):
        load_scene(tmp_path / "absent.usda")


def test_binary_garbage(tmp_path):
    path = tmp_path / "garbage.usdc"
    path.write_bytes(b"PXR-USDC" + bytes(range(256)) * 4)
    with pytest.raises(SceneError) as info:
        load_scene(path)
    assert str(path) in str(info.value)


def test_unknown_declared_method(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda")
    from pxr import Vt

    stage.GetRootLayer().customLayerData = {"visreuse": {"methods": Vt.StringArray(["restir", "magic"])}}
    scene = load_scene(save(stage))
    with pytest.raises(SceneError, match="customLayerData.visreuse.methods.*magic"):
        make_plan(scene)
