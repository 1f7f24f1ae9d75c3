"""Implicit gprims (Cube, Sphere, Cylinder, Cone, Capsule, Plane) tessellated into polygons,
as Hydra does before drawing them; every tessellated prim is recorded.

Surfaces of revolution share one builder: a profile of (radius, z) points revolved about +Z
(poles where the radius is 0, flat caps where an end radius is not), then the prim's `axis`
applied by a cyclic permutation of coordinates (a rotation, so the winding stays outward).
"""

from __future__ import annotations

import numpy as np
from pxr import UsdGeom

from core.ir import SceneError

from .mesh import Polygons, build_meshes
from .stage import StageContext

SEGMENTS = 32  # around the axis
RINGS = 16  # pole to pole on a sphere (half on each capsule cap)
IMPLICIT = (UsdGeom.Cube, UsdGeom.Sphere, UsdGeom.Cylinder, UsdGeom.Cone, UsdGeom.Capsule, UsdGeom.Plane)


def is_implicit(prim) -> bool:
    return any(prim.IsA(t) for t in IMPLICIT)


def load_implicit(ctx: StageContext, prim) -> list:
    path = str(prim.GetPath())
    points, counts, indices = tessellate(ctx, prim)
    if not np.all(np.isfinite(points)):
        raise SceneError(path, None, "size/radius/height give non-finite points")
    ctx.approximate(
        "implicit surface tessellated",
        path,
        "implicit gprims (Cube, Sphere, "
        "Cylinder, Cone, Capsule, Plane) "
        f"tessellated into polygons ({SEGMENTS} segments around the axis)",
    )
    return build_meshes(ctx, prim, Polygons(points, counts, indices, np.arange(len(counts))))


def _number(ctx, prim, attr, name: str, positive: bool = True) -> float:
    value = float(ctx.value(prim, attr))
    if not np.isfinite(value) or (positive and value <= 0):
        raise SceneError(str(prim.GetPath()), name, f"{value} must be a finite number > 0")
    return value


def tessellate(ctx: StageContext, prim):
    """(points (N, 3), counts, indices) in the prim's local space."""
    if prim.IsA(UsdGeom.Cube):
        s = _number(ctx, prim, UsdGeom.Cube(prim).GetSizeAttr(), "size") / 2
        return _cube(s)
    if prim.IsA(UsdGeom.Sphere):
        r = _number(ctx, prim, UsdGeom.Sphere(prim).GetRadiusAttr(), "radius")
        angles = np.linspace(-np.pi / 2, np.pi / 2, RINGS + 1)
        profile = np.stack([r * np.cos(angles), r * np.sin(angles)], 1)
        profile[[0, -1], 0] = 0.0
        return _revolve(profile)
    if prim.IsA(UsdGeom.Plane):
        g = UsdGeom.Plane(prim)
        w = _number(ctx, prim, g.GetWidthAttr(), "width") / 2
        l = _number(ctx, prim, g.GetLengthAttr(), "length") / 2
        points = np.array([[-w, -l, 0], [w, -l, 0], [w, l, 0], [-w, l, 0]], float)
        return _axis(ctx, prim, g.GetAxisAttr(), points), np.array([4]), np.arange(4)
    g = {UsdGeom.Cylinder: UsdGeom.Cylinder, UsdGeom.Cone: UsdGeom.Cone, UsdGeom.Capsule: UsdGeom.Capsule}
    cls = next(c for c in g if prim.IsA(c))
    shape = cls(prim)
    r = _number(ctx, prim, shape.GetRadiusAttr(), "radius")
    h = _number(ctx, prim, shape.GetHeightAttr(), "height") / 2
    if cls is UsdGeom.Cylinder:
        profile = np.array([[r, -h], [r, h]])
    elif cls is UsdGeom.Cone:
        profile = np.array([[r, -h], [0.0, h]])
    else:  # capsule: height is the cylinder between the two hemispheres
        a = np.linspace(0, np.pi / 2, RINGS // 2 + 1)
        bottom = np.stack([r * np.cos(a[::-1]), -h - r * np.sin(a[::-1])], 1)
        top = np.stack([r * np.cos(a), h + r * np.sin(a)], 1)
        profile = np.concatenate([bottom, top])
        profile[[0, -1], 0] = 0.0
    points, counts, indices = _revolve(profile)
    return _axis(ctx, prim, shape.GetAxisAttr(), points), counts, indices


def _axis(ctx, prim, attr, points: np.ndarray) -> np.ndarray:
    axis = ctx.value(prim, attr)
    if axis == "Z":
        return points
    if axis == "X":
        return points[:, [2, 0, 1]]
    if axis == "Y":
        return points[:, [1, 2, 0]]
    raise SceneError(str(prim.GetPath()), "axis", f"{axis!r} is not X, Y or Z")


def _cube(s: float):
    corners = np.array([[x, y, z] for z in (-s, s) for y in (-s, s) for x in (-s, s)], float)
    # each face counter-clockwise seen from outside
    faces = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]]
    return corners, np.full(6, 4), np.array(faces).reshape(-1)


def _revolve(profile: np.ndarray):
    """profile (K, 2) of (radius, z), bottom to top -> polygons of the surface of revolution."""
    phi = np.linspace(0, 2 * np.pi, SEGMENTS, endpoint=False)
    points: list[np.ndarray] = []
    rings: list[np.ndarray] = []
    for r, z in profile:
        start = sum(len(p) for p in points)
        if r == 0:
            points.append(np.array([[0.0, 0.0, z]]))
            rings.append(np.full(SEGMENTS, start))
        else:
            points.append(np.stack([r * np.cos(phi), r * np.sin(phi), np.full(SEGMENTS, z)], 1))
            rings.append(start + np.arange(SEGMENTS))
    j, j1 = np.arange(SEGMENTS), (np.arange(SEGMENTS) + 1) % SEGMENTS
    counts: list[np.ndarray] = []
    indices: list[np.ndarray] = []
    for a, b in zip(rings[:-1], rings[1:]):
        quad = np.stack([a[j], a[j1], b[j1], b[j]], 1)  # east then north: outward
        if a[0] == a[1]:  # bottom pole
            counts.append(np.full(SEGMENTS, 3))
            indices.append(quad[:, [0, 2, 3]].reshape(-1))
        elif b[0] == b[1]:  # top pole
            counts.append(np.full(SEGMENTS, 3))
            indices.append(quad[:, [0, 1, 2]].reshape(-1))
        else:
            counts.append(np.full(SEGMENTS, 4))
            indices.append(quad.reshape(-1))
    if profile[0, 0] > 0:  # bottom cap faces -Z
        counts.append(np.full(1, SEGMENTS))
        indices.append(rings[0][::-1])
    if profile[-1, 0] > 0:
        counts.append(np.full(1, SEGMENTS))
        indices.append(rings[-1])
    return (np.concatenate(points), np.concatenate(counts).astype(np.int64), np.concatenate(indices).astype(np.int64))
