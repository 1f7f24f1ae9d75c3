"""The USD loader against hand-computed expectations."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from pxr import Gf, UsdGeom, UsdLux
from usd_builders import bind_preview_surface, minimal_stage, save

from core.emitters import FIELDS, emitter_records
from pipeline.blackbody import blackbody_rgb
from pipeline.camera_rays import primary_ray
from pipeline.usd.loader import DEFAULT_RESOLUTION, load_scene, resolution_source
from pipeline.usd.mesh import fan_triangulate


def test_minimal_scene(tmp_path):
    scene = load_scene(save(minimal_stage(tmp_path / "s.usda")))
    assert scene.resolution == (160, 120) and scene.frames == 1 and scene.fps == 24.0
    assert scene.camera.path == "/World/Cam"
    assert scene.camera.tan_half_fov_y == pytest.approx(10.0 / 20.0)
    assert scene.camera.near == pytest.approx(1.0) and scene.camera.far == pytest.approx(1e6)
    mesh = scene.meshes[0]
    np.testing.assert_array_equal(mesh.indices, [[0, 1, 2], [0, 2, 3]])
    np.testing.assert_allclose(mesh.albedo, [0.18] * 3)
    np.testing.assert_allclose(mesh.emission, [0, 0, 0])
    assert [l.type for l in scene.lights] == ["rect"]


def test_gf_row_vector_is_transposed(tmp_path):
    scene = load_scene(save(minimal_stage(tmp_path / "s.usda")))
    np.testing.assert_allclose(scene.camera.to_world[0] @ [0, 0, 0, 1], [0, 1, 5, 1])


def test_primary_ray_through_known_camera(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda", resolution=(4, 2))
    cam = UsdGeom.Camera(stage.GetPrimAtPath("/World/Cam"))
    cam.AddRotateYOp().Set(90.0)  # looks along -X (local -Z rotated +90 deg about Y)
    scene = load_scene(save(stage))
    t = 0.5  # tan_half_fov_y = (20 / 2) / 20
    o, d = primary_ray(scene, 0, 0, 0)  # top-left pixel: centre (0.5, 0.5) of 4x2
    x = (2 * 0.5 / 4 - 1) * t * 2.0  # aspect 2
    y = (1 - 2 * 0.5 / 2) * t
    # camera -> world rotation: R_y(90) maps local (x, y, z) to (z, y, -x)
    expected = np.array([-1.0, y, -x]) / math.sqrt(x * x + y * y + 1)
    np.testing.assert_allclose(o, [0, 1, 5])
    np.testing.assert_allclose(d, expected, atol=1e-12)
    _, centre = primary_ray(scene, 0, 1.5, 0.5)  # between the 4 middle pixels: straight ahead
    np.testing.assert_allclose(centre, [-1, 0, 0], atol=1e-12)


def test_resolution_argument_and_default(tmp_path):
    path = save(minimal_stage(tmp_path / "s.usda", resolution=None))
    assert load_scene(path).resolution == DEFAULT_RESOLUTION
    assert resolution_source(path) == "default"
    assert load_scene(path, resolution=(32, 16)).resolution == (32, 16)
    other = save(minimal_stage(tmp_path / "t.usda"))
    assert resolution_source(other) == "/Render/Settings"


def test_camera_by_path(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda")
    second = UsdGeom.Camera.Define(stage, "/World/Second")
    second.GetFocalLengthAttr().Set(10.0)
    second.GetVerticalApertureAttr().Set(10.0)
    second.GetHorizontalApertureAttr().Set(10.0 * 160 / 120)  # the image's aspect: no conform
    scene = load_scene(save(stage), camera="/World/Second")
    assert scene.camera.path == "/World/Second" and scene.camera.tan_half_fov_y == pytest.approx(0.5)


def _light(stage, **attrs):
    light = UsdLux.LightAPI(stage.GetPrimAtPath("/World/Light"))
    for name, value in attrs.items():
        getattr(light, f"Get{name}Attr")().Set(value)


def test_light_radiance_product(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda")
    _light(stage, Intensity=3.0, Exposure=2.0, Color=Gf.Vec3f(0.5, 1.0, 0.25))
    light = load_scene(save(stage)).lights[0]
    np.testing.assert_allclose(light.radiance, np.array([0.5, 1.0, 0.25]) * 3.0 * 4.0, rtol=1e-6)


def test_normalize_divides_by_world_area(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda")
    rect = UsdLux.RectLight(stage.GetPrimAtPath("/World/Light"))
    rect.GetWidthAttr().Set(2.0)
    rect.GetHeightAttr().Set(0.5)
    rect.AddScaleOp().Set(Gf.Vec3f(3.0, 1.0, 1.0))  # world area = 6 * 0.5 = 3
    _light(stage, Intensity=12.0, Normalize=True)
    light = load_scene(save(stage)).lights[0]
    np.testing.assert_allclose(light.radiance, [4.0, 4.0, 4.0], rtol=1e-6)
    assert (light.width, light.height) == (2.0, 0.5)


def test_colour_temperature_6500_is_white_ish(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda")
    _light(stage, EnableColorTemperature=True, ColorTemperature=6500.0)
    rgb = load_scene(save(stage)).lights[0].radiance
    assert rgb @ [0.2126, 0.7152, 0.0722] == pytest.approx(1.0, rel=1e-6)
    np.testing.assert_allclose(rgb, [1, 1, 1], atol=0.06)
    warm = blackbody_rgb(2700.0)
    assert warm[0] > warm[1] > warm[2]


def test_rect_emitter_record_frame(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda")  # at (0, 2, 0), rotateX -90: faces down
    rect = UsdLux.RectLight(stage.GetPrimAtPath("/World/Light"))
    rect.GetWidthAttr().Set(2.0)
    rect.GetHeightAttr().Set(1.0)
    scene = load_scene(save(stage))
    r = emitter_records(scene, 0)[0].astype(np.float64)
    # local X stays X; local Y -> world -Z; local Z -> world +Y, so the light emits along -Y
    np.testing.assert_allclose(r[FIELDS["p"]], [-1.0, 2.0, 0.5], atol=1e-6)
    np.testing.assert_allclose(r[FIELDS["a"]], [2.0, 0.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(r[FIELDS["b"]], [0.0, 0.0, -1.0], atol=1e-6)
    np.testing.assert_allclose(r[FIELDS["n"]], [0.0, -1.0, 0.0], atol=1e-6)
    assert r[17] == pytest.approx(2.0)


def test_sphere_light_variants(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda")
    s = UsdLux.SphereLight.Define(stage, "/World/Bulb")
    s.GetRadiusAttr().Set(0.5)
    s.GetIntensityAttr().Set(8.0)
    p = UsdLux.SphereLight.Define(stage, "/World/Point")
    p.GetRadiusAttr().Set(0.5)
    p.GetIntensityAttr().Set(8.0)
    p.GetTreatAsPointAttr().Set(True)
    z = UsdLux.SphereLight.Define(stage, "/World/Zero")
    z.GetRadiusAttr().Set(0.0)
    z.GetIntensityAttr().Set(8.0)
    lights = {l.path: l for l in load_scene(save(stage)).lights}
    assert lights["/World/Bulb"].type == "sphere" and lights["/World/Bulb"].radius == 0.5
    assert lights["/World/Point"].type == "point"
    np.testing.assert_allclose(lights["/World/Point"].radiance, [8 * math.pi * 0.25] * 3, rtol=1e-6)
    assert lights["/World/Zero"].type == "point"
    np.testing.assert_allclose(lights["/World/Zero"].radiance, [8.0] * 3)


@pytest.mark.parametrize("angle", [0.53, 10.0, 60.0, 90.0, 179.0])
def test_normalized_distant_light_gives_irradiance_intensity_at_any_angle(tmp_path, angle):
    """The UsdLux size factor: uniform radiance L over a cone of half-angle t <= 90 degrees gives
    irradiance L pi sin^2(t) at normal incidence, which normalize makes `intensity`."""
    stage = minimal_stage(tmp_path / "s.usda")
    d = UsdLux.DistantLight.Define(stage, "/World/Sun")
    d.GetAngleAttr().Set(angle)
    d.GetIntensityAttr().Set(5.0)
    d.GetNormalizeAttr().Set(True)
    sun = [l for l in load_scene(save(stage)).lights if l.type == "distant"][0]
    half = math.radians(angle) / 2
    np.testing.assert_allclose(sun.radiance * math.pi * math.sin(half) ** 2, [5.0] * 3, rtol=1e-6)
    assert sun.angle_deg == pytest.approx(angle)


def test_distant_light_angle_is_clipped_to_the_schemas_range(tmp_path):
    """angle is defined on [0, 360): 200 degrees is a cone wider than a hemisphere (normalized by
    (2 - sin^2 t) pi), 400 is clipped to the whole sphere, -5 to a delta light."""
    stage = minimal_stage(tmp_path / "s.usda")
    for name, angle in (("Wide", 200.0), ("Over", 400.0), ("Neg", -5.0)):
        d = UsdLux.DistantLight.Define(stage, f"/World/{name}")
        d.GetAngleAttr().Set(angle)
        d.GetIntensityAttr().Set(5.0)
        d.GetNormalizeAttr().Set(True)
    suns = {l.path: l for l in load_scene(save(stage)).lights}
    half = math.radians(100.0)
    np.testing.assert_allclose(suns["/World/Wide"].radiance * (2 - math.sin(half) ** 2) * math.pi, [5.0] * 3)
    assert suns["/World/Over"].angle_deg == 360.0 and suns["/World/Neg"].angle_deg == 0.0
    np.testing.assert_allclose(suns["/World/Neg"].radiance, [5.0] * 3)  # a delta light: irradiance


def test_normalized_sphere_light_is_continuous_at_radius_zero(tmp_path):
    """normalize keeps a sphere's radiant intensity at intensity / 4 for any radius; radius 0 is
    that limit, not a 4x jump."""
    stage = minimal_stage(tmp_path / "s.usda")
    for name, radius in (("Zero", 0.0), ("Tiny", 1e-3)):
        s = UsdLux.SphereLight.Define(stage, f"/World/{name}")
        s.GetRadiusAttr().Set(radius)
        s.GetIntensityAttr().Set(8.0)
        s.GetNormalizeAttr().Set(True)
    lights = {l.path: l for l in load_scene(save(stage)).lights}
    tiny = lights["/World/Tiny"]
    np.testing.assert_allclose(lights["/World/Zero"].radiance, tiny.radiance * math.pi * 1e-6, rtol=1e-5)
    np.testing.assert_allclose(lights["/World/Zero"].radiance, [2.0] * 3)


@pytest.mark.parametrize("kelvin", [1000.0, 1500.0, 1667.0, 4000.0, 10000.0, 20000.0])
def test_colour_temperature_is_usds_own_function(tmp_path, kelvin):
    """UsdLux.BlackbodyTemperatureAsRgb itself, clamped to [1000, 10000] K as USD does."""
    stage = minimal_stage(tmp_path / "s.usda")
    _light(stage, EnableColorTemperature=True, ColorTemperature=kelvin)
    rgb = load_scene(save(stage)).lights[0].radiance
    np.testing.assert_allclose(rgb, UsdLux.BlackbodyTemperatureAsRgb(kelvin), rtol=1e-6)
    if kelvin > 10000:
        np.testing.assert_allclose(rgb, UsdLux.BlackbodyTemperatureAsRgb(10000.0), rtol=1e-6)


def test_x_up_stage_is_rotated_to_y_up_and_recorded(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda")
    stage.SetMetadata("upAxis", "X")
    scene = load_scene(save(stage))
    # USD (x, y, z) -> (-y, x, z): the camera at (0, 1, 5) lands at (-1, 0, 5), +X becomes +Y
    np.testing.assert_allclose(scene.camera.to_world[0][:3, 3], [-1, 0, 5])
    np.testing.assert_allclose(scene.camera.to_world[0][:3, :3] @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    assert "upAxis X" in {a["kind"] for a in scene.approximations}


def test_zero_intensity_light_is_kept(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda")
    _light(stage, Intensity=0.0)
    np.testing.assert_array_equal(load_scene(save(stage)).lights[0].radiance, [0, 0, 0])


def test_z_up_stage_is_rotated_to_y_up(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda", up="Z")
    scene = load_scene(save(stage))
    # the camera at USD (0, 1, 5) in a Z-up world: (x, y, z) -> (x, z, -y) = (0, 5, -1)
    np.testing.assert_allclose(scene.camera.to_world[0][:3, 3], [0, 5, -1])
    # a USD +Z (up) vector becomes +Y
    np.testing.assert_allclose(scene.camera.to_world[0][:3, :3] @ [0, 0, 1], [0, 1, 0], atol=1e-12)


def test_meters_per_unit(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda", mpu=0.01)
    scene = load_scene(save(stage))
    np.testing.assert_allclose(scene.camera.to_world[0][:3, 3], [0, 0.01, 0.05])
    assert scene.camera.near == pytest.approx(0.01)
    m = scene.meshes[0].to_world[0]
    world = m @ [1, 0, 1, 1]
    np.testing.assert_allclose(world[:3], [0.01, 0, 0.01])


def test_time_sampled_xform_interpolates(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda")
    stage.SetStartTimeCode(0)
    stage.SetEndTimeCode(4)
    op = UsdGeom.Xformable(stage.GetPrimAtPath("/World/Floor")).AddTranslateOp()
    op.Set(Gf.Vec3d(0, 0, 0), 0)
    op.Set(Gf.Vec3d(4, 0, 0), 4)
    scene = load_scene(save(stage))
    assert scene.frames == 5 and scene.animated and not scene.camera_animated
    np.testing.assert_allclose(scene.meshes[0].to_world[:, 0, 3], [0, 1, 2, 3, 4])


def test_pentagon_fan_triangulation():
    tris = fan_triangulate(np.array([5, 3]), np.array([10, 11, 12, 13, 14, 20, 21, 22]))
    np.testing.assert_array_equal(tris, [[10, 11, 12], [10, 12, 13], [10, 13, 14], [20, 21, 22]])


def test_material_colours_and_left_handed(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda")
    bind_preview_surface(stage, "/World/Floor", diffuse=(0.2, 0.4, 0.6), emissive=(1, 2, 3))
    UsdGeom.Mesh(stage.GetPrimAtPath("/World/Floor")).GetOrientationAttr().Set("leftHanded")
    mesh = load_scene(save(stage)).meshes[0]
    np.testing.assert_allclose(mesh.albedo, [0.2, 0.4, 0.6], rtol=1e-6)
    np.testing.assert_allclose(mesh.emission, [1, 2, 3])
    assert mesh.left_handed


def test_degenerate_triangle_is_kept_and_not_emitting(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda")
    m = UsdGeom.Mesh(stage.GetPrimAtPath("/World/Floor"))
    m.GetPointsAttr().Set([(0, 0, 0), (1, 0, 0), (0, 0, -1), (2, 0, 0)])
    m.GetFaceVertexCountsAttr().Set([3, 3])
    m.GetFaceVertexIndicesAttr().Set([0, 1, 2, 0, 1, 3])  # second is collinear
    bind_preview_surface(stage, "/World/Floor", emissive=(1, 1, 1))
    scene = load_scene(save(stage))
    assert len(scene.meshes[0].indices) == 2
    assert sum(1 for r in emitter_records(scene, 0) if r[0] == 5) == 1


def test_invisible_meshes_are_skipped(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda")
    UsdGeom.Imageable(stage.GetPrimAtPath("/World/Floor")).MakeInvisible()
    assert load_scene(save(stage)).meshes == []


def test_custom_layer_data(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda")
    stage.GetRootLayer().customLayerData = {"visreuse": {"purpose": "p", "vpl": {"count": 64, "clamp": 2.5}}}
    scene = load_scene(save(stage))
    assert scene.declared["purpose"] == "p"
    assert (scene.vpl.count, scene.vpl.clamp) == (64, 2.5)
    stage.GetRootLayer().customLayerData = {"visreuse": {"vpl": True}}
    assert load_scene(save(stage)).vpl.count == 256


@given(st.lists(st.integers(3, 9), min_size=1, max_size=20))
def test_fan_triangulation_counts(counts):
    counts = np.array(counts)
    indices = np.arange(counts.sum())
    tris = fan_triangulate(counts, indices)
    assert len(tris) == int(np.sum(counts - 2))
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    face_of = np.repeat(np.arange(len(counts)), counts)
    # every triangle uses its own face's first vertex and two consecutive ones of that face
    assert np.all(face_of[tris[:, 0]] == face_of[tris[:, 2]])
    assert np.all(np.isin(tris[:, 0], starts))
    assert np.all(tris[:, 2] - tris[:, 1] == 1)


def test_invisible_light_is_skipped(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda")
    UsdLux.SphereLight.Define(stage, "/World/Bulb")
    UsdGeom.Imageable(stage.GetPrimAtPath("/World/Light")).MakeInvisible()
    assert [light.path for light in load_scene(save(stage)).lights] == ["/World/Bulb"]
