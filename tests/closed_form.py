"""Closed forms for render tests (pbrt-v4's analytic-scene idea)."""

from __future__ import annotations

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdRender, UsdShade

from core.emitters import emitter_records
from pipeline.camera_rays import primary_ray


def polygon_irradiance(x: np.ndarray, n: np.ndarray, vertices: np.ndarray, radiance: float) -> np.ndarray:
    """Irradiance at points x (P, 3) with normal n from a uniform Lambertian polygon (Lambert 1760):
    E = L / 2 * |sum_i theta_i (n . gamma_i)|, theta_i the angle subtended by edge i and gamma_i
    the unit normal of the plane through x and that edge. Valid when the polygon is wholly above
    the surface's tangent plane (the test scenes are placed so)."""
    total = np.zeros(len(x))
    k = len(vertices)
    for i in range(k):
        a = vertices[i] - x
        b = vertices[(i + 1) % k] - x
        a /= np.linalg.norm(a, axis=1, keepdims=True)
        b /= np.linalg.norm(b, axis=1, keepdims=True)
        theta = np.arccos(np.clip((a * b).sum(axis=1), -1, 1))
        g = np.cross(a, b)
        g /= np.linalg.norm(g, axis=1, keepdims=True)
        total += theta * (g @ n)
    return radiance / 2 * np.abs(total)


# A Lambertian floor under a rect light, no occluder: the reference's closed-form test scene.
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
    cam.AddRotateXOp().Set(-90.0)  # look straight down at the floor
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
            xs.append(o + d * (-o[1] / d[1]))  # hit on the floor plane y = 0
    xs = np.array(xs)
    E = polygon_irradiance(xs, np.array([0.0, 1.0, 0.0]), quad, L)
    E[(xs - p) @ n_light <= 0] = 0.0  # behind a one-sided emitter's plane: no light
    return (ALBEDO / np.pi * E).reshape(h, w)


def floor_under_sphere(path, height, radius, offset=0.0):
    """The floor and camera of floor_under_rect under a sphere light of `radius` whose centre is
    `height` above the floor (height > radius: every floor point sees the whole sphere)."""
    floor_under_rect(path, 1.0, 0.0, (1.0, 1.0), 0.0)
    stage = Usd.Stage.Open(str(path))
    stage.RemovePrim("/World/Light")
    light = UsdLux.SphereLight.Define(stage, "/World/Light")
    light.GetRadiusAttr().Set(radius)
    light.GetIntensityAttr().Set(10.0)
    light.AddTranslateOp().Set(Gf.Vec3d(offset, height, 0))
    stage.GetRootLayer().Save()
    return path


def expected_sphere_image(scene) -> np.ndarray:
    """A uniform Lambertian sphere of radiance L seen whole from x is a disk of solid angle
    pi sin^2(theta_max) around the centre's direction: E = pi L (r / d)^2 cos(beta), beta the
    angle between the normal and the centre's direction (exact for a sphere wholly above the
    tangent plane), so the floor's radiance is rho L r^2 h / d^3."""
    rec = emitter_records(scene, 0)[0].astype(np.float64)
    centre, L, r = rec[1:4], rec[13], rec[16]
    w, h = scene.resolution
    xs = []
    for py in range(h):
        for px in range(w):
            o, d = primary_ray(scene, 0, px, py)
            xs.append(o + d * (-o[1] / d[1]))
    d = np.linalg.norm(centre - np.array(xs), axis=1)
    return (ALBEDO * L * r * r * centre[1] / d**3).reshape(h, w)
