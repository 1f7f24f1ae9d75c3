"""The scene preview's geometry (reports/sections/preview_geometry.py) measured against the IR it
comes from: each light drawn as its true shape and size, the spot cone at its angle, the dome in
its texture's colours, meshes in their albedo, the camera frustum at its field of view; and one
real off-screen render (EGL) of a stage holding every light kind."""

from __future__ import annotations

import math

import numpy as np
import OpenImageIO as oiio
import pytest
from pxr import Gf, UsdLux
from usd_builders import minimal_stage, save

from core.ir import Camera, Light, Mesh, Scene, Shaping, Texture
from reports.images import srgb
from reports.sections import preview_geometry as pg
from reports.sections.preview import preview_all


def pose(rotate_x_deg: float = 0.0, at=(0.0, 0.0, 0.0)) -> np.ndarray:
    """(1, 4, 4): a rotation about X, then a translation."""
    c, s = math.cos(math.radians(rotate_x_deg)), math.sin(math.radians(rotate_x_deg))
    m = np.eye(4)
    m[1:3, 1:3] = [[c, -s], [s, c]]
    m[:3, 3] = at
    return m[None]


def scene(lights, meshes=(), textures=()) -> Scene:
    cam = Camera("/Cam", pose(0.0, (0.0, 1.0, 5.0)), tan_half_fov_y=0.5, near=0.01, far=100.0)
    floor = Mesh(
        "/Floor",
        np.array([[-1, 0, 1], [1, 0, 1], [1, 0, -1], [-1, 0, -1]], np.float32),
        np.array([[0, 1, 2], [0, 2, 3]], np.uint32),
        pose(),
        albedo=np.array([0.18, 0.5, 0.8]),
        emission=np.zeros(3),
    )
    return Scene("t.usda", (32, 18), 1, 24.0, cam, [floor, *meshes], list(lights), textures=list(textures))


def shapes_of(sc, kind):
    return [s for s in pg.scene_shapes(sc) if s.kind == kind]


def test_area_lights_are_drawn_at_their_size_and_place():
    rect = Light("/Rect", "rect", pose(-90.0, (0.2, 2.0, 0.0)), np.ones(3), width=0.6, height=0.3)
    disk = Light("/Disk", "disk", pose(0.0, (0.0, 1.0, -1.0)), np.ones(3), radius=0.25)
    sphere = Light("/Sphere", "sphere", pose(0.0, (1.0, 0.5, 0.0)), np.ones(3), radius=0.1)
    sc = scene([rect, disk, sphere])
    (r,) = shapes_of(sc, "rect light")
    # rotated -90 degrees about X: the rectangle lies in the world XZ plane at y = 2
    xmin, xmax, ymin, ymax, zmin, zmax = r.poly.bounds
    assert (xmax - xmin, ymax - ymin, zmax - zmin) == pytest.approx((0.6, 0.0, 0.3))
    assert r.poly.center == pytest.approx((0.2, 2.0, 0.0))
    (d,) = shapes_of(sc, "disk light")
    offsets = d.poly.points - np.array([0.0, 1.0, -1.0])
    assert np.abs(offsets[:, 2]).max() < 1e-9  # flat, in the local XY plane
    assert np.linalg.norm(offsets, axis=1).max() == pytest.approx(0.25)
    (s,) = shapes_of(sc, "sphere light")
    assert np.linalg.norm(s.poly.points - [1.0, 0.5, 0.0], axis=1) == pytest.approx(0.1)


def test_a_spot_light_has_a_cone_of_its_shaping_angle_along_its_axis():
    spot = Light("/Spot", "disk", pose(-90.0, (0.0, 2.0, 0.0)), np.ones(3), radius=0.05, shaping=Shaping(30.0))
    wide = Light("/Wide", "point", pose(0.0, (0.0, 1.0, 0.0)), np.ones(3), shaping=Shaping(90.0))
    (cone,) = shapes_of(scene([spot, wide]), "spot cone")  # a 90-degree cone is no cone
    apex = np.array([0.0, 2.0, 0.0])
    rays = cone.poly.points - apex
    far = rays[np.linalg.norm(rays, axis=1) > 1e-9]
    axis = np.array([0.0, -1.0, 0.0])  # local -Z rotated -90 degrees about X: straight down
    angles = np.degrees(np.arccos(far @ axis / np.linalg.norm(far, axis=1)))
    assert angles.max() == pytest.approx(30.0, abs=1e-4)  # float32 points


def test_distant_light_is_an_arrow_along_its_direction_and_point_a_small_sphere():
    sun = Light("/Sun", "distant", pose(-60.0), np.ones(3))
    point = Light("/P", "point", pose(0.0, (0.3, 1.5, 0.0)), np.ones(3))
    sc = scene([sun, point])
    (arrow,) = shapes_of(sc, "distant light")
    d = pg.direction(sun.to_world[0])
    along = arrow.poly.points @ d
    tip = arrow.poly.points[np.argmax(along)]
    tail = arrow.poly.points[np.argmin(along)]
    assert np.cross(tip - tail, d) == pytest.approx(np.zeros(3), abs=0.05 * np.linalg.norm(tip - tail))
    (p,) = shapes_of(sc, "point light")
    _, extent = pg.bounds(sc)
    radius = np.linalg.norm(p.poly.points - [0.3, 1.5, 0.0], axis=1)
    assert radius == pytest.approx(0.012 * extent)


def test_dome_is_a_sky_shell_in_its_texture_colours():
    sky = np.zeros((8, 16, 3), np.float32)
    sky[:4] = (0.2, 0.4, 1.0)  # upper hemisphere blue (row 0 = latitude +90)
    sky[4:] = (0.3, 0.2, 0.1)  # lower hemisphere brown
    dome = Light("/Dome", "dome", pose(), np.ones(3), texture=sky)
    sc = scene([dome])
    (shell,) = shapes_of(sc, "dome light")
    centre, extent = pg.bounds(sc)
    y = shell.poly.points[:, 1] - centre[1]
    rgb = shell.poly["rgb"]
    upper, lower = rgb[y > 0.2 * extent], rgb[y < -0.2 * extent]
    assert (upper[:, 2] > upper[:, 0]).all() and (lower[:, 0] > lower[:, 2]).all()
    assert np.linalg.norm(shell.poly.points - centre, axis=1) == pytest.approx(0.8 * extent, rel=1e-6)


def test_meshes_take_their_albedo_and_a_textured_one_its_mean_colour():
    tex = Texture("t.png", np.stack([np.full((2, 2), v, np.float32) for v in (0.1, 0.2, 0.6)], axis=-1))
    textured = Mesh(
        "/Tex",
        np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32),
        np.array([[0, 1, 2]], np.uint32),
        pose(),
        albedo=np.ones(3),
        emission=np.zeros(3),
        albedo_texture=0,
    )
    sc = scene([], meshes=[textured], textures=[tex])
    floor, tex_mesh = shapes_of(sc, "mesh")
    assert floor.colour == pytest.approx(tuple(srgb(np.array([0.18, 0.5, 0.8]))))
    assert tex_mesh.colour == pytest.approx(tuple(srgb(np.array([0.1, 0.2, 0.6]))))


def test_camera_frustum_spans_the_field_of_view():
    sc = scene([])
    (f,) = shapes_of(sc, "camera frustum")
    eye, corners = f.poly.points[0], f.poly.points[1:]
    forward = np.array([0.0, 0.0, -1.0])
    rays = corners - eye
    depth = rays @ forward
    assert np.abs(rays[:, 1]) / depth == pytest.approx(0.5)  # tan_half_fov_y
    assert np.abs(rays[:, 0]) / depth == pytest.approx(0.5 * 32 / 18)  # times the aspect


def test_a_stage_with_every_light_kind_renders_off_screen(tmp_path):
    st = minimal_stage(tmp_path / "all.usda", resolution=(32, 18))
    for i, cls in enumerate((UsdLux.DiskLight, UsdLux.SphereLight)):
        light = cls.Define(st, f"/World/L{i}")
        light.AddTranslateOp().Set(Gf.Vec3d(i - 0.5, 1.5, 0))
        light.AddRotateXOp().Set(-90.0)
    UsdLux.ShapingAPI.Apply(st.GetPrimAtPath("/World/L0")).CreateShapingConeAngleAttr(25.0)
    UsdLux.DistantLight.Define(st, "/World/Sun").AddRotateXOp().Set(-45.0)
    UsdLux.DomeLight.Define(st, "/World/Sky")
    path = save(st)
    out = tmp_path / "p.png"
    gone = tmp_path / "gone.usda"
    assert preview_all([(path, out), (str(gone), tmp_path / "q.png")]) == [None, f"scene file {str(gone)!r} not found"]
    img = oiio.ImageBuf(str(out)).get_pixels(oiio.UINT8)
    assert img.shape[1] == 2 * 360 and img.std() > 5  # two views, and something drawn
