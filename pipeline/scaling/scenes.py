"""Scenes generated for the scaling benchmarks, written as .usda into a folder of the caller's.

Same conventions as scenes/author.py (metres, Y-up, UsdRender.Settings, subdivision "none");
geometry goes in through numpy arrays (Vt.*.FromNumpy) so a million triangles author in
seconds, and the emitters are the triangles of one emissive mesh, so 100k emitters are one
prim (100k UsdLux prims would measure USD authoring, not light sampling).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pxr import Gf, UsdGeom, UsdLux, Vt

from scenes.author import GREY, WHITE, camera, material

RESOLUTION = (320, 180)


def _stage(path: Path, purpose: str, resolution=RESOLUTION):
    from pxr import Usd, UsdRender

    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    stage.GetRootLayer().customLayerData = {"visreuse": {"purpose": purpose}}
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/World").GetPrim())
    UsdRender.Settings.Define(stage, "/Render/Settings").GetResolutionAttr().Set(Gf.Vec2i(*resolution))
    stage.SetMetadata("renderSettingsPrimPath", "/Render/Settings")
    return stage


def _mesh(stage, prim: str, points: np.ndarray, faces: np.ndarray, mat) -> None:
    """faces: (F, 3) or (F, 4) vertex indices."""
    from pxr import UsdShade

    m = UsdGeom.Mesh.Define(stage, prim)
    m.GetPointsAttr().Set(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(points, np.float32)))
    m.GetFaceVertexCountsAttr().Set(Vt.IntArray.FromNumpy(np.full(len(faces), faces.shape[1], np.int32)))
    m.GetFaceVertexIndicesAttr().Set(Vt.IntArray.FromNumpy(np.ascontiguousarray(faces.ravel(), np.int32)))
    m.GetSubdivisionSchemeAttr().Set(UsdGeom.Tokens.none)
    UsdShade.MaterialBindingAPI.Apply(m.GetPrim()).Bind(mat)


def _floor(stage, half: float = 10.0) -> None:
    pts = np.array([(-half, 0, half), (half, 0, half), (half, 0, -half), (-half, 0, -half)], float)
    _mesh(stage, "/World/floor", pts, np.array([[0, 1, 2, 3]]), material(stage, "grey", GREY))


def _boxes(stage, rng, count: int = 12) -> None:
    """Box occluders on the floor, so shadow rays have something to hit."""
    pts, faces = [], []
    quads = np.array([(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (3, 7, 6, 2), (0, 4, 7, 3), (1, 2, 6, 5)])
    corners = np.array(
        [(-1, -1, -1), (1, -1, -1), (1, 1, -1), (-1, 1, -1), (-1, -1, 1), (1, -1, 1), (1, 1, 1), (-1, 1, 1)], float
    )
    for i in range(count):
        centre = np.array([rng.uniform(-7, 7), 0.5, rng.uniform(-7, 7)])
        size = np.array([rng.uniform(0.3, 1.0), 0.5, rng.uniform(0.3, 1.0)])
        pts.append(centre + corners * size)
        faces.append(quads + 8 * i)
    _mesh(stage, "/World/boxes", np.concatenate(pts), np.concatenate(faces), material(stage, "white", WHITE))


def light_scene(folder: Path, emitters: int, resolution=RESOLUTION, seed: int = 7) -> Path:
    """`emitters` small downward-facing emissive triangles 1.5..3 m over a 20 m floor with box
    occluders. The total power is held constant (emission ~ 1/emitters) so images stay exposed alike."""
    path = Path(folder) / f"lights_{emitters}.usda"
    stage = _stage(path, f"scaling: {emitters} emissive triangles", resolution)
    rng = np.random.default_rng(seed)
    _floor(stage)
    _boxes(stage, rng)
    c = np.stack([rng.uniform(-9, 9, emitters), rng.uniform(1.5, 3.0, emitters), rng.uniform(-9, 9, emitters)], 1)
    tri = np.array([(0, 0, 0), (0.06, 0, 0), (0, 0, 0.06)])  # x, z winding: normal -Y
    points = (c[:, None, :] + tri[None]).reshape(-1, 3)
    radiance = 5.0 * 3000.0 / emitters
    _mesh(
        stage,
        "/World/panels",
        points,
        np.arange(3 * emitters).reshape(-1, 3),
        material(stage, "emit", (0.0, 0.0, 0.0), (radiance, radiance * 0.9, radiance * 0.8)),
    )
    camera(stage, (0, 6, 12), (0, 0, 0), 50.0)
    stage.GetRootLayer().Save()
    return path


def triangle_scene(folder: Path, triangles: int, resolution=RESOLUTION, moving: bool = False) -> Path:
    """A tessellated sphere occluder of about `triangles` triangles over a floor, under four
    sphere lights: the BVH grows, the lighting does not. moving: plus a small box that slides
    across the floor every frame (16 frames), so each frame's ray tracing structure must follow
    one small mesh while the large one stays put."""
    from pxr import Usd

    path = Path(folder) / f"{'moving' if moving else 'triangles'}_{triangles}.usda"
    stage = _stage(
        path, f"scaling: an occluder of ~{triangles} triangles" + (" and a moving box" if moving else ""), resolution
    )
    _floor(stage)
    n = max(2, int(round(np.sqrt(triangles / 2))))  # n x n quads, 2 triangles each
    theta, phi = np.meshgrid(np.linspace(0, np.pi, n + 1), np.linspace(0, 2 * np.pi, n + 1), indexing="ij")
    pts = np.stack([np.sin(theta) * np.cos(phi), np.cos(theta) + 1.5, np.sin(theta) * np.sin(phi)], -1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    a = (i * (n + 1) + j).ravel()
    b, c, d = a + 1, a + n + 2, a + n + 1
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    _mesh(stage, "/World/occluder", pts, faces, material(stage, "white", WHITE))
    if moving:
        frames = 16
        stage.SetStartTimeCode(0)
        stage.SetEndTimeCode(frames - 1)
        box = UsdGeom.Xform.Define(stage, "/World/mover")
        op = box.AddTranslateOp()
        for t in (0, frames - 1):
            op.Set(Gf.Vec3d(-3.0 + 6.0 * t / (frames - 1), 0.4, 2.0), Usd.TimeCode(t))
        corners = (
            np.array(
                [(-1, -1, -1), (1, -1, -1), (1, 1, -1), (-1, 1, -1), (-1, -1, 1), (1, -1, 1), (1, 1, 1), (-1, 1, 1)],
                float,
            )
            * 0.4
        )
        quads = np.array([(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (3, 7, 6, 2), (0, 4, 7, 3), (1, 2, 6, 5)])
        _mesh(stage, "/World/mover/box", corners, quads, material(stage, "white", WHITE))
    for k, (x, z) in enumerate(((-2, -2), (2, -2), (-2, 2), (2, 2))):
        light = UsdLux.SphereLight.Define(stage, f"/World/Lights/l{k}")
        light.GetRadiusAttr().Set(0.1)
        light.GetIntensityAttr().Set(300.0)
        UsdGeom.Xformable(light).AddTranslateOp().Set(Gf.Vec3d(x, 4.0, z))
    camera(stage, (0, 5, 8), (0, 0.8, 0), 50.0)
    stage.GetRootLayer().Save()
    return path
