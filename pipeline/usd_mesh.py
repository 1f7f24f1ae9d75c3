"""UsdGeom.Mesh -> ir.Mesh: validated polygons, fan triangulation, UsdPreviewSurface colours."""
from __future__ import annotations

import numpy as np
from pxr import UsdGeom, UsdShade

from .ir import Mesh, SceneError
from .usd_stage import StageContext

DEFAULT_ALBEDO = (0.18, 0.18, 0.18)     # UsdPreviewSurface's diffuseColor fallback
PLANARITY_TOLERANCE = 1e-4              # relative to the polygon's diameter


def fan_triangulate(counts: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """(T, 3) triangles (v0, vi, vi+1) of each polygon, in face order; winding as authored."""
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
    tris_per_face = counts.astype(np.int64) - 2
    face = np.repeat(np.arange(len(counts)), tris_per_face)
    # i-th triangle of its face: 0 .. count-3
    local = np.arange(len(face)) - np.repeat(np.cumsum(tris_per_face) - tris_per_face, tris_per_face)
    base = starts[face]
    tri = np.stack([indices[base], indices[base + local + 1], indices[base + local + 2]], axis=1)
    return tri.astype(np.uint32)


def nonplanar_faces(points: np.ndarray, counts: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """Face numbers of polygons (> 3 vertices) off their plane by > tolerance * diameter."""
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
    bad = []
    for k in np.unique(counts[counts > 3]):
        faces = np.nonzero(counts == k)[0]
        ring = points[indices[starts[faces][:, None] + np.arange(k)]]          # (P, k, 3)
        nxt = np.roll(ring, -1, axis=1)
        # Newell's normal: robust for concave and nearly degenerate polygons
        normal = np.stack([np.sum((ring[..., 1] - nxt[..., 1]) * (ring[..., 2] + nxt[..., 2]), 1),
                           np.sum((ring[..., 2] - nxt[..., 2]) * (ring[..., 0] + nxt[..., 0]), 1),
                           np.sum((ring[..., 0] - nxt[..., 0]) * (ring[..., 1] + nxt[..., 1]), 1)], 1)
        length = np.linalg.norm(normal, axis=1)
        diameter = np.max(np.linalg.norm(ring[:, :, None] - ring[:, None], axis=-1), axis=(1, 2))
        ok = length > 0                       # zero-area polygons are degenerate, not non-planar
        centre = ring.mean(axis=1, keepdims=True)
        dist = np.zeros(len(faces))
        dist[ok] = np.max(np.abs(np.einsum("pkc,pc->pk", ring[ok] - centre[ok],
                                           normal[ok] / length[ok, None])), axis=1)
        bad.extend(faces[dist > PLANARITY_TOLERANCE * diameter].tolist())
    return np.array(sorted(bad), dtype=np.int64)


def _colour(prim_path: str, name: str, value, default) -> np.ndarray:
    rgb = np.array(default if value is None else value, dtype=np.float64).reshape(-1)
    if rgb.shape != (3,) or not np.all(np.isfinite(rgb)) or np.any(rgb < 0):
        raise SceneError(prim_path, name, f"colour {rgb.tolist()} must be 3 finite values >= 0")
    return rgb


def _shader_input(ctx: StageContext, shader: UsdShade.Shader, name: str, default) -> np.ndarray:
    path = str(shader.GetPath())
    inp = shader.GetInput(name)
    if not inp:
        return _colour(path, f"inputs:{name}", None, default)
    value = None
    for attr in inp.GetValueProducingAttributes():
        if UsdShade.Output.IsOutput(attr):     # wired to a texture or other node: not a constant
            raise SceneError(path, f"inputs:{name}",
                             f"connected to {attr.GetPath()}: textures and shader networks are "
                             "not supported, only constant colours")
        value = ctx.value(attr.GetPrim(), attr)
    if value is None and not inp.GetValueProducingAttributes():
        value = ctx.value(shader.GetPrim(), inp.GetAttr())
    return _colour(path, f"inputs:{name}", value, default)


def material_colours(ctx: StageContext, prim) -> tuple[np.ndarray, np.ndarray]:
    """(albedo, emission) from the bound material's UsdPreviewSurface, else displayColor."""
    path = str(prim.GetPath())
    material, _ = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
    if not material:
        display = UsdGeom.Gprim(prim).GetDisplayColorAttr()
        value = ctx.value(prim, display) if display.HasAuthoredValue() else None
        if value is not None and len(value) > 1:
            raise SceneError(path, "primvars:displayColor", "per-face/vertex colours are not supported")
        albedo = _colour(path, "primvars:displayColor", value[0] if value else None, DEFAULT_ALBEDO)
        return albedo, np.zeros(3)
    shader, _, _ = material.ComputeSurfaceSource()
    mat_path = str(material.GetPath())
    if not shader:
        raise SceneError(mat_path, "outputs:surface", "material has no surface shader")
    shader_id = shader.GetIdAttr().Get()
    if shader_id != "UsdPreviewSurface":
        raise SceneError(str(shader.GetPath()), "info:id",
                         f"shader {shader_id!r} is not supported (only UsdPreviewSurface)")
    opacity = shader.GetInput("opacity")
    if opacity and opacity.GetAttr().HasAuthoredValue() and ctx.value(shader.GetPrim(), opacity.GetAttr()) != 1.0:
        raise SceneError(str(shader.GetPath()), "inputs:opacity", "transparency is not supported")
    return (_shader_input(ctx, shader, "diffuseColor", DEFAULT_ALBEDO),
            _shader_input(ctx, shader, "emissiveColor", (0.0, 0.0, 0.0)))


def load_mesh(ctx: StageContext, prim) -> Mesh:
    path = str(prim.GetPath())
    mesh = UsdGeom.Mesh(prim)
    points = ctx.value(prim, mesh.GetPointsAttr())
    counts = ctx.value(prim, mesh.GetFaceVertexCountsAttr())
    indices = ctx.value(prim, mesh.GetFaceVertexIndicesAttr())
    points = np.array(points if points is not None else [], dtype=np.float64).reshape(-1, 3)
    counts = np.array(counts if counts is not None else [], dtype=np.int64)
    indices = np.array(indices if indices is not None else [], dtype=np.int64)
    if not np.all(np.isfinite(points)):
        raise SceneError(path, "points", "contains NaN or Inf")
    if np.any(counts < 3):
        face = int(np.nonzero(counts < 3)[0][0])
        raise SceneError(path, "faceVertexCounts", f"face {face} has {counts[face]} vertices (< 3)")
    if counts.sum() != len(indices):
        raise SceneError(path, "faceVertexCounts",
                         f"counts sum to {counts.sum()} but faceVertexIndices has {len(indices)}")
    if len(indices) and (indices.min() < 0 or indices.max() >= len(points)):
        raise SceneError(path, "faceVertexIndices",
                         f"index out of range [0, {len(points)}): min {indices.min()}, max {indices.max()}")
    bad = nonplanar_faces(points, counts, indices)
    if len(bad):
        raise SceneError(path, "faceVertexIndices",
                         f"{len(bad)} non-planar polygon(s), first face {bad[0]}: "
                         "triangulate it or make it planar")
    if len(counts) == 0:
        raise SceneError(path, "faceVertexCounts", "mesh has no faces")
    handed = ctx.value(prim, mesh.GetOrientationAttr())
    albedo, emission = material_colours(ctx, prim)
    return Mesh(path, points.astype(np.float32), fan_triangulate(counts, indices), ctx.to_world(prim),
                albedo, emission, left_handed=(handed == UsdGeom.Tokens.leftHanded))
