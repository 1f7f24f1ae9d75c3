"""Author the bundled scenes: `python -m scenes.author` (re)writes scenes/usd/*.usda.

One function per scene; the file name is the scene id. Conventions of every scene: metres,
Y-up, metersPerUnit 1, a camera whose apertures match the resolution's aspect, a
UsdRender.Settings prim at /Render/Settings, meshes with subdivisionScheme "none".
"""

from __future__ import annotations

import math
import sys
from fractions import Fraction
from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdRender, UsdShade, Vt

OUT = Path(__file__).resolve().parent / "usd"
WHITE, GREY, RED, GREEN = (0.8, 0.8, 0.8), (0.5, 0.5, 0.5), (0.63, 0.065, 0.05), (0.14, 0.45, 0.09)


# ---- building blocks -------------------------------------------------------------------------


def new_stage(
    name: str, purpose: str, resolution=(160, 120), frames: int = 1, extra=None, folder: Path | None = None
) -> Usd.Stage:
    path = (folder or OUT) / f"{name}.usda"
    path.parent.mkdir(parents=True, exist_ok=True)
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    if frames > 1:
        stage.SetStartTimeCode(0)
        stage.SetEndTimeCode(frames - 1)
        stage.SetTimeCodesPerSecond(24)
        stage.SetFramesPerSecond(24)
    stage.GetRootLayer().customLayerData = {"visreuse": {"purpose": purpose, **(extra or {})}}
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/World").GetPrim())
    settings = UsdRender.Settings.Define(stage, "/Render/Settings")
    settings.GetResolutionAttr().Set(Gf.Vec2i(*resolution))
    stage.SetMetadata("renderSettingsPrimPath", "/Render/Settings")
    return stage


def _fma(a: float, b: float, c: float) -> float:
    """a * b + c rounded once (math.fma from Python 3.13), exactly through fractions."""
    return float(Fraction(a) * Fraction(b) + Fraction(c))


def _norm(v) -> float:
    """|v| as the BLAS of the machine that authored the bundled files computed it (x0 * x0, then
    the other squares added with fused multiply-adds), on every CPU: np.linalg.norm goes through
    the BLAS, whose kernels differ by CPU (an AVX-512 one rounded the rect lights' frames of
    shader_ball.usda differently in the last digit), and the bundled files must be what this
    script writes anywhere (tests/test_scenes.py, tests/test_wild_scene.py)."""
    x, y, z = (float(c) for c in v)
    return math.sqrt(_fma(z, z, _fma(y, y, x * x)))


def frame_matrix(position, forward, up=(0, 1, 0)) -> Gf.Matrix4d:
    """A Gf (row-vector) matrix whose local -Z points along `forward`, +Y close to `up`."""
    f = np.asarray(forward, float)
    f /= _norm(f)
    x = np.cross(f, up)
    if _norm(x) < 1e-9:
        x = np.cross(f, (0, 0, 1))
    x /= _norm(x)
    y = np.cross(x, f)
    rows = [list(x) + [0], list(y) + [0], list(-f) + [0], list(map(float, position)) + [1]]
    return Gf.Matrix4d(*[v for row in rows for v in row])


def camera(stage, position, target, fov_y_deg: float, path="/World/Camera", times=None):
    cam = UsdGeom.Camera.Define(stage, path)
    w, h = UsdRender.Settings.Get(stage, "/Render/Settings").GetResolutionAttr().Get()
    focal = 20.0
    vertical = 2 * focal * math.tan(math.radians(fov_y_deg) / 2)
    cam.GetFocalLengthAttr().Set(focal)
    cam.GetVerticalApertureAttr().Set(vertical)
    cam.GetHorizontalApertureAttr().Set(vertical * w / h)
    cam.GetClippingRangeAttr().Set(Gf.Vec2f(0.01, 1000.0))
    op = cam.AddTransformOp()
    if times is None:
        op.Set(frame_matrix(position, np.subtract(target, position)))
    else:
        for t, (p, tg) in times.items():
            op.Set(frame_matrix(p, np.subtract(tg, p)), Usd.TimeCode(t))
    return cam


_materials: dict = {}


def material(stage, name: str, diffuse=WHITE, emissive=None) -> UsdShade.Material:
    path = f"/World/Looks/{name}"
    mat = UsdShade.Material.Get(stage, path)
    if mat:
        return mat
    mat = UsdShade.Material.Define(stage, path)
    shader = UsdShade.Shader.Define(stage, f"{path}/Surface")
    shader.CreateIdAttr("UsdPreviewSurface")
    shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(*diffuse))
    if emissive is not None:
        shader.CreateInput("emissiveColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(*emissive))
    mat.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
    return mat


def mesh(stage, path, points, counts, indices, mat=None, orientation=None):
    m = UsdGeom.Mesh.Define(stage, path)
    m.GetPointsAttr().Set(Vt.Vec3fArray([Gf.Vec3f(*map(float, p)) for p in points]))
    m.GetFaceVertexCountsAttr().Set(Vt.IntArray([int(c) for c in counts]))
    m.GetFaceVertexIndicesAttr().Set(Vt.IntArray([int(i) for i in indices]))
    m.GetSubdivisionSchemeAttr().Set(UsdGeom.Tokens.none)
    if orientation:
        m.GetOrientationAttr().Set(orientation)
    if mat is not None:
        UsdShade.MaterialBindingAPI.Apply(m.GetPrim()).Bind(mat)
    return m


def box_geometry(centre, size, yaw_deg: float = 0.0):
    """8 corners and 6 outward (counter-clockwise from outside) quads of a box."""
    sx, sy, sz = (s / 2 for s in size)
    c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    pts = []
    for x, y, z in [(-1, -1, -1), (1, -1, -1), (1, 1, -1), (-1, 1, -1), (-1, -1, 1), (1, -1, 1), (1, 1, 1), (-1, 1, 1)]:
        lx, ly, lz = x * sx, y * sy, z * sz
        pts.append((centre[0] + c * lx + s * lz, centre[1] + ly, centre[2] - s * lx + c * lz))
    quads = [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (3, 7, 6, 2), (0, 4, 7, 3), (1, 2, 6, 5)]
    return pts, quads


def boxes(stage, path, specs, mat):
    """One mesh of several boxes: specs = [(centre, size, yaw_deg), ...]."""
    points, indices = [], []
    for centre, size, yaw in specs:
        pts, quads = box_geometry(centre, size, yaw)
        base = len(points)
        points += pts
        indices += [base + i for q in quads for i in q]
    return mesh(stage, path, points, [4] * (len(indices) // 4), indices, mat)


def quad(stage, path, corner, edge_u, edge_v, mat):
    """A rectangle corner, corner+u, corner+u+v, corner+v (normal along u x v)."""
    c, u, v = (np.asarray(a, float) for a in (corner, edge_u, edge_v))
    return mesh(stage, path, [c, c + u, c + u + v, c + v], [4], [0, 1, 2, 3], mat)


def room(stage, half_x, height, half_z, wall_mats=None, open_front=True):
    """Floor, ceiling and walls of a box room [-hx,hx] x [0,h] x [-hz,hz], normals inward."""
    white = material(stage, "white", WHITE)
    mats = {
        "floor": white,
        "ceiling": white,
        "back": white,
        "left": white,
        "right": white,
        "front": white,
        **(wall_mats or {}),
    }
    hx, h, hz = half_x, height, half_z
    quad(stage, "/World/Room/floor", (-hx, 0, hz), (2 * hx, 0, 0), (0, 0, -2 * hz), mats["floor"])
    quad(stage, "/World/Room/ceiling", (-hx, h, -hz), (2 * hx, 0, 0), (0, 0, 2 * hz), mats["ceiling"])
    quad(stage, "/World/Room/back", (-hx, 0, -hz), (2 * hx, 0, 0), (0, h, 0), mats["back"])
    quad(stage, "/World/Room/left", (-hx, 0, hz), (0, 0, -2 * hz), (0, h, 0), mats["left"])
    quad(stage, "/World/Room/right", (hx, 0, -hz), (0, 0, 2 * hz), (0, h, 0), mats["right"])
    if not open_front:
        quad(stage, "/World/Room/front", (hx, 0, hz), (-2 * hx, 0, 0), (0, h, 0), mats["front"])


def rect_light(stage, path, position, facing, width, height, intensity, color=(1, 1, 1), **extra):
    light = UsdLux.RectLight.Define(stage, path)
    light.GetWidthAttr().Set(width)
    light.GetHeightAttr().Set(height)
    light.GetIntensityAttr().Set(intensity)
    light.GetColorAttr().Set(Gf.Vec3f(*color))
    _light_extras(light, extra)
    light.AddTransformOp().Set(frame_matrix(position, facing, up=(0, 0, -1) if abs(facing[1]) > 0.9 else (0, 1, 0)))
    return light


def sphere_light(stage, path, position, radius, intensity, color=(1, 1, 1), **extra):
    light = UsdLux.SphereLight.Define(stage, path)
    light.GetRadiusAttr().Set(radius)
    light.GetIntensityAttr().Set(intensity)
    light.GetColorAttr().Set(Gf.Vec3f(*color))
    _light_extras(light, extra)
    light.AddTranslateOp().Set(Gf.Vec3d(*map(float, position)))
    return light


def _light_extras(light, extra):
    if "kelvin" in extra:
        light.GetEnableColorTemperatureAttr().Set(True)
        light.GetColorTemperatureAttr().Set(float(extra["kelvin"]))
    if extra.get("normalize"):
        light.GetNormalizeAttr().Set(True)
    if "exposure" in extra:
        light.GetExposureAttr().Set(float(extra["exposure"]))


# ---- the scenes ------------------------------------------------------------------------------


def cornell():
    stage = new_stage("cornell", "Cornell-like box, one white ceiling rect light: the basic, monochrome, static case")
    room(stage, 1.0, 2.0, 1.0, {"left": material(stage, "red", RED), "right": material(stage, "green", GREEN)})
    boxes(
        stage,
        "/World/Boxes",
        [((-0.35, 0.6, -0.3), (0.55, 1.2, 0.55), 18.0), ((0.4, 0.3, 0.3), (0.55, 0.6, 0.55), -17.0)],
        material(stage, "white"),
    )
    rect_light(stage, "/World/Lights/ceiling", (0, 1.98, 0), (0, -1, 0), 0.5, 0.4, 20.0)
    # 13 mm off the box's axis: centred, the floor and ceiling seams project onto the image's
    # diagonals through pixel centres, where a primary ray meets wall and floor at the same t and
    # which one it reports is the traversal's order (Embree's differs from the others' there).
    camera(stage, (0.013, 1, 3.9), (0.013, 1, 0), 45.0)
    return stage


def colour_leak():
    stage = new_stage(
        "colour_leak",
        "three coloured small lights and blocker walls: regions lit "
        "by a subset of colours (e.g. green and blue only) measure colour leak",
        resolution=(192, 108),
    )
    grey = material(stage, "grey", GREY)
    quad(stage, "/World/floor", (-4, 0, 4), (8, 0, 0), (0, 0, -8), grey)
    boxes(
        stage,
        "/World/Blockers",
        [((-1.0, 0.75, 0), (0.1, 1.5, 3.0), 0.0), ((1.0, 0.75, 0), (0.1, 1.5, 3.0), 0.0)],
        material(stage, "white"),
    )
    for name, x, colour in (("red", -2.0, (1, 0, 0)), ("green", 0.0, (0, 1, 0)), ("blue", 2.0, (0, 0, 1))):
        rect_light(stage, f"/World/Lights/{name}", (x, 2.5, 0), (0, -1, 0), 0.3, 0.3, 60.0, colour)
    camera(stage, (0, 5.5, 6.5), (0, 0, 0), 45.0)
    return stage


def petit_coin():
    stage = new_stage(
        "petit_coin", "a small cluttered room lit by 40 small warm/white lights: shadow noise from many occluders"
    )
    rng = np.random.default_rng(7)
    room(stage, 2.0, 2.5, 2.0)
    specs = []
    for _ in range(24):
        w, h, d = rng.uniform(0.15, 0.5), rng.uniform(0.2, 1.4), rng.uniform(0.15, 0.5)
        x, z = rng.uniform(-1.7, 1.7), rng.uniform(-1.8, 0.8)
        specs.append(((x, h / 2, z), (w, h, d), float(rng.uniform(0, 90))))
    for x, z in ((-1.2, -1.2), (1.2, -1.2), (0.0, -0.4)):  # pillars
        specs.append(((x, 1.25, z), (0.12, 2.5, 0.12), 0.0))
    boxes(stage, "/World/Clutter", specs, material(stage, "clutter", (0.6, 0.55, 0.5)))
    for i in range(40):
        kelvin = float(rng.choice([2700.0, 3000.0, 4000.0, 6500.0]))
        if i % 2:
            sphere_light(
                stage,
                f"/World/Lights/bulb{i:02d}",
                (rng.uniform(-1.8, 1.8), rng.uniform(0.3, 2.2), rng.uniform(-1.8, 1.5)),
                0.04,
                150.0,
                kelvin=kelvin,
            )
        else:
            rect_light(
                stage,
                f"/World/Lights/panel{i:02d}",
                (rng.uniform(-1.8, 1.8), 2.49, rng.uniform(-1.8, 1.5)),
                (0, -1, 0),
                0.12,
                0.12,
                80.0,
                kelvin=kelvin,
            )
    camera(stage, (0, 1.4, 1.9), (0, 0.6, -1.0), 60.0)
    return stage


def moving_occluder():
    frames = 16
    stage = new_stage(
        "moving_occluder",
        "an occluder moves across a floor under a rect light while the camera pans: temporal delay and reprojection",
        frames=frames,
    )
    quad(stage, "/World/floor", (-3, 0, 3), (6, 0, 0), (0, 0, -6), material(stage, "grey", GREY))
    occluder = UsdGeom.Xform.Define(stage, "/World/Occluder")
    op = occluder.AddTranslateOp()
    for t in (0, frames - 1):  # two keys: USD interpolates linearly in between
        op.Set(Gf.Vec3d(-1.5 + 3.0 * t / (frames - 1), 1.0, 0.0), Usd.TimeCode(t))
    boxes(stage, "/World/Occluder/box", [((0, 0, 0), (0.6, 0.1, 0.6), 0.0)], material(stage, "white", WHITE))
    rect_light(stage, "/World/Lights/key", (0, 3.0, 0), (0, -1, 0), 0.8, 0.8, 40.0)
    keys = {
        t: ((-0.6 + 1.2 * t / (frames - 1), 3.5, 5.0), (0.3 * (t / (frames - 1) - 0.5), 0.3, 0.0))
        for t in (0, frames - 1)
    }
    camera(stage, None, None, 40.0, times=keys)
    return stage


def many_lights():
    stage = new_stage(
        "many_lights",
        "about 4000 small emitters (sphere lights and emissive "
        "triangles) over a floor with occluders: light sampling at scale",
    )
    rng = np.random.default_rng(11)
    quad(stage, "/World/floor", (-10, 0, 10), (20, 0, 0), (0, 0, -20), material(stage, "grey", GREY))
    boxes(
        stage,
        "/World/Occluders",
        [
            (
                (rng.uniform(-8, 8), 0.5, rng.uniform(-8, 8)),
                (rng.uniform(0.3, 1.0), 1.0, rng.uniform(0.3, 1.0)),
                float(rng.uniform(0, 90)),
            )
            for _ in range(30)
        ],
        material(stage, "white", WHITE),
    )
    for i in range(1000):
        sphere_light(
            stage,
            f"/World/Bulbs/b{i:04d}",
            (round(rng.uniform(-9, 9), 3), round(rng.uniform(0.4, 2.0), 3), round(rng.uniform(-9, 9), 3)),
            0.02,
            400.0,
            color=((1.0, 0.85, 0.7) if i % 2 else (0.8, 0.9, 1.0)),
        )
    for k, colour in enumerate(((6.0, 5.0, 4.0), (4.0, 5.0, 6.0), (5.0, 5.0, 5.0))):
        points, indices = [], []
        for _ in range(1000):
            c = np.array([rng.uniform(-9, 9), rng.uniform(1.5, 3.0), rng.uniform(-9, 9)])
            base = len(points)
            # a small downward-facing triangle (x, z winding gives normal -Y)
            points += [c, c + (0.06, 0, 0), c + (0, 0, 0.06)]
            indices += [base, base + 1, base + 2]
        mesh(
            stage,
            f"/World/Panels/p{k}",
            np.round(points, 3),
            [3] * 1000,
            indices,
            material(stage, f"emit{k}", (0.0, 0.0, 0.0), colour),
        )
    camera(stage, (0, 6, 12), (0, 0, 0), 50.0)
    return stage


def vpl_room():
    stage = new_stage(
        "vpl_room",
        "a closed room lit by one small disk light aimed at a green wall "
        "(a red one behind it): the first bounce (VPLs, instant radiosity) lights the "
        "room, and its green, red and white VPLs measure colour leak under indirect "
        "light, as the seed's colour-leak figure does",
        extra={"vpl": {"count": 256, "clamp": 10.0}},
    )
    room(
        stage,
        2.0,
        3.0,
        2.0,
        {"left": material(stage, "red", RED), "right": material(stage, "green", GREEN)},
        open_front=False,
    )
    boxes(stage, "/World/Box", [((0.3, 0.5, -0.5), (0.8, 1.0, 0.8), 25.0)], material(stage, "white"))
    disk = UsdLux.DiskLight.Define(stage, "/World/Lights/spot")
    disk.GetRadiusAttr().Set(0.05)
    disk.GetIntensityAttr().Set(3000.0)
    disk.AddTransformOp().Set(frame_matrix((-1.5, 1.5, 0.0), (1, 0, 0)))
    camera(stage, (0, 1.5, 1.9), (0.3, 1.2, -1.0), 70.0)
    return stage


def hard_cases():
    stage = new_stage(
        "hard_cases",
        "numerical stability: a tiny very bright light beside a dim "
        "large one, grazing and touching lights, a degenerate triangle, a "
        "zero-intensity light",
    )
    grey = material(stage, "grey", GREY)
    quad(stage, "/World/floor", (-3, 0, 3), (6, 0, 0), (0, 0, -6), grey)
    boxes(stage, "/World/Box", [((1.0, 0.25, -0.5), (0.5, 0.5, 0.5), 0.0)], material(stage, "white"))
    # a mesh whose second triangle is degenerate (collinear vertices): kept, emits nothing
    mesh(
        stage,
        "/World/Degenerate",
        [(-1.5, 0.0, -1.0), (-0.5, 0.0, -1.0), (-1.0, 0.8, -1.0), (0.0, 0.2, -1.0), (0.5, 0.2, -1.0), (1.0, 0.2, -1.0)],
        [3, 3],
        [0, 1, 2, 3, 4, 5],
        grey,
    )
    sphere_light(stage, "/World/Lights/tiny_bright", (-1.0, 0.5, 0.0), 1e-4, 1e8)
    rect_light(stage, "/World/Lights/dim_large", (0.0, 2.5, 0.0), (0, -1, 0), 3.0, 3.0, 0.5)
    # grazing: facing almost along the floor, 2 degrees below the horizon
    rect_light(
        stage,
        "/World/Lights/grazing",
        (-2.5, 0.1, 1.0),
        (math.cos(math.radians(2)), -math.sin(math.radians(2)), 0.0),
        0.4,
        0.1,
        30.0,
    )
    # touching: lying on the box's top face, emitting upward
    rect_light(stage, "/World/Lights/touching", (1.0, 0.5, -0.5), (0, 1, 0), 0.3, 0.3, 10.0)
    sphere_light(stage, "/World/Lights/off", (0.5, 1.0, 1.0), 0.1, 0.0)
    camera(stage, (0, 2.5, 4.5), (0, 0.3, 0), 50.0)
    return stage


def sky_texture(width: int = 64, height: int = 32) -> np.ndarray:
    """A small procedural lat-long sky (OpenEXR layout, row 0 = the zenith): blue overhead, paler
    at the horizon, a warm glow around the sun's direction, dark ground below the horizon."""
    theta = np.pi * (np.arange(height) + 0.5) / height  # polar angle from +Y
    lon = np.pi * (1 - 2 * (np.arange(width) + 0.5) / width)
    st = np.sin(theta)[:, None]
    d = np.stack(
        [
            st * np.sin(lon)[None, :],
            np.broadcast_to(np.cos(theta)[:, None], (height, width)),
            st * np.cos(lon)[None, :],
        ],
        -1,
    )
    up = np.clip(d[..., 1], 0, 1)[..., None]
    sky = (1 - up) * np.array([0.55, 0.65, 0.8]) + up * np.array([0.12, 0.25, 0.6])
    sun = np.array(SUN_DIRECTION) / np.linalg.norm(SUN_DIRECTION)
    glow = np.clip(d @ sun, 0, 1)[..., None] ** 8 * np.array([1.2, 0.8, 0.4])
    ground = np.array([0.08, 0.07, 0.06])
    return np.where(d[..., 1:2] > 0, sky + glow, ground).astype(np.float32)


SUN_DIRECTION = (0.5, 0.6, 0.35)  # towards the sun, in the dome's frame (= world here)
SKY_WRITTEN = "2026:12:15 15:41:56"  # the sky EXR's DateTime


def sky_and_sun():
    """A DistantLight sun and a textured DomeLight sky over boxes on a ground plane."""
    stage = new_stage(
        "sky_and_sun",
        "outdoor light: a DistantLight sun and a textured DomeLight "
        "sky (lat-long EXR, importance-sampled by texel) over boxes; the sky is seen "
        "as the background",
        resolution=(160, 90),
    )
    import OpenImageIO as oiio

    sky_file = OUT / "sky_and_sun.sky.exr"
    out = oiio.ImageOutput.create(str(sky_file))
    spec = oiio.ImageSpec(64, 32, 3, oiio.HALF)
    spec.attribute("compression", "zip")
    # OpenImageIO stamps the file with the time of writing unless told one: the bundled file's,
    # so that authoring again writes the same bytes (tests/test_scenes.py)
    spec.attribute("DateTime", SKY_WRITTEN)
    out.open(str(sky_file), spec)
    out.write_image(sky_texture())
    out.close()
    grey = material(stage, "grey", GREY)
    quad(stage, "/World/ground", (-6, 0, 6), (12, 0, 0), (0, 0, -12), grey)
    boxes(
        stage,
        "/World/Boxes",
        [
            ((-1.0, 0.5, 0.0), (1.0, 1.0, 1.0), 20.0),
            ((0.9, 0.75, -0.6), (0.8, 1.5, 0.8), -10.0),
            ((0.2, 0.25, 1.2), (0.5, 0.5, 0.5), 45.0),
        ],
        material(stage, "white", WHITE),
    )
    dome = UsdLux.DomeLight.Define(stage, "/World/Lights/sky")
    dome.CreateTextureFileAttr().Set(Sdf.AssetPath(sky_file.name))
    dome.CreateTextureFormatAttr().Set(UsdLux.Tokens.latlong)
    dome.CreateIntensityAttr(1.0)
    sun = UsdLux.DistantLight.Define(stage, "/World/Lights/sun")
    sun.CreateAngleAttr(0.0)  # a delta direction: Mitsuba's reference has no cone emitter
    sun.CreateIntensityAttr(3.0)
    sun.CreateColorAttr(Gf.Vec3f(1.0, 0.92, 0.8))
    sun.AddTransformOp().Set(frame_matrix((0, 0, 0), tuple(-x for x in SUN_DIRECTION)))
    camera(stage, (0, 2.2, 5.5), (0, 0.5, 0), 45.0)
    return stage


SCENES = [cornell, colour_leak, petit_coin, moving_occluder, many_lights, vpl_room, hard_cases, sky_and_sun]


def write_scenes(authors, names: list[str] | None = None) -> None:
    """Author and save each scene (only those named, when names are given)."""
    for author in authors:
        if names and author.__name__ not in names:
            continue
        stage = author()
        stage.GetRootLayer().Save()
        path = Path(stage.GetRootLayer().realPath)
        print(f"wrote {path.name} in {path.parent} ({path.stat().st_size / 1024:.0f} KiB)")


def main(names: list[str] | None = None) -> None:
    write_scenes(SCENES, names)


if __name__ == "__main__":
    main(sys.argv[1:])
