"""UsdGeom.Mesh (or a tessellated implicit gprim) -> ir.Mesh list: validated polygons,
triangulated (pipeline.usd.triangulate), split into one IR mesh per material where
GeomSubsets bind materials, with primvar colours and texture coordinates per triangle corner.

What is not honoured exactly is recorded on the StageContext: subdivision surfaces (rendered
as the control cage, refine level 0, as Hydra Storm does by default), authored normals
(geometric normals are used, also on deforming meshes), non-planar polygons (judged at the first
frame), time-sampled points whose count changes. Time-sampled points of a fixed count deform the
mesh per frame (Mesh.points_per_frame); the triangulation is the first frame's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pxr import UsdGeom, UsdShade

from core.ir import Mesh, SceneError

from .material import Look, check_colour, material_look, no_material_look
from .stage import StageContext
from .triangulate import Triangulation, nonplanar_faces, triangulate

DEFAULT_ALBEDO = (0.18, 0.18, 0.18)


@dataclass
class Polygons:
    points: np.ndarray  # (N, 3) float64, local space
    counts: np.ndarray  # (F,) int64
    indices: np.ndarray  # (I,) int64
    faces: np.ndarray  # faces to render (holeIndices removed)
    left_handed: bool = False
    frames: np.ndarray | None = None  # (F, N, 3) float64 points per frame of a deforming mesh


def fan_triangulate(counts: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """(T, 3) triangles (v0, vi, vi+1) of each polygon, in face order (kept for callers that
    author convex polygons; the loader ear-clips)."""
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
    tris_per_face = counts.astype(np.int64) - 2
    face = np.repeat(np.arange(len(counts)), tris_per_face)
    local = np.arange(len(face)) - np.repeat(np.cumsum(tris_per_face) - tris_per_face, tris_per_face)
    base = starts[face]
    tri = np.stack([indices[base], indices[base + local + 1], indices[base + local + 2]], axis=1)
    return tri.astype(np.uint32)


def read_polygons(ctx: StageContext, prim, points=None) -> Polygons | None:
    """The mesh's validated polygons; `points` (F, N, 3) overrides the authored ones (skinned
    points per frame). None when the mesh has nothing to render (recorded)."""
    path = str(prim.GetPath())
    mesh = UsdGeom.Mesh(prim)
    if points is None:
        points = points_per_frame(ctx, prim, mesh.GetPointsAttr())
    frames = None
    if points is not None and np.ndim(points) == 3:
        frames = np.asarray(points, np.float64)
        if not np.all(np.isfinite(frames)):
            raise SceneError(path, "points", "contains NaN or Inf (at some frame)")
        points, frames = frames[0], (frames if len(frames) > 1 else None)
    counts = ctx.first_frame_value(prim, mesh.GetFaceVertexCountsAttr(), "faceVertexCounts")
    indices = ctx.first_frame_value(prim, mesh.GetFaceVertexIndicesAttr(), "faceVertexIndices")
    points = np.array(points if points is not None else [], dtype=np.float64).reshape(-1, 3)
    counts = np.array(counts if counts is not None else [], dtype=np.int64)
    indices = np.array(indices if indices is not None else [], dtype=np.int64)
    validate_polygons(path, points, counts, indices)
    faces = np.arange(len(counts))
    holes = mesh.GetHoleIndicesAttr().Get(ctx.t0)
    if holes is not None and len(holes):
        holes = np.asarray(holes, np.int64)
        if holes.min() < 0 or holes.max() >= len(counts):
            raise SceneError(
                path, "holeIndices", f"face index out of range [0, {len(counts)}): min {holes.min()}, max {holes.max()}"
            )
        faces = np.setdiff1d(faces, holes)
    if len(faces) == 0:
        ctx.approximate("empty mesh", path, "a mesh with no faces (or only holes) is skipped")
        return None
    _record_shading(ctx, prim, mesh)
    handed = ctx.value(prim, mesh.GetOrientationAttr())
    return Polygons(points, counts, indices, faces, handed == UsdGeom.Tokens.leftHanded, frames)


def points_per_frame(ctx: StageContext, prim, attr):
    """The authored points: (N, 3) when not time-sampled (or absent: None), else (F, N, 3) at
    every frame's time code (USD interpolates between samples as it does for any reader)."""
    if not attr.ValueMightBeTimeVarying() or len(ctx.times) < 2:
        return attr.Get(ctx.t0)
    values = [attr.Get(t) for t in ctx.times]
    frames = [np.asarray(v if v is not None else [], np.float64).reshape(-1, 3) for v in values]
    if any(len(f) != len(frames[0]) for f in frames):
        ctx.approximate(
            "time-sampled point count",
            str(prim.GetPath()),
            "time-sampled points whose count changes between frames: the first frame's points are used for every frame",
            "points",
        )
        return frames[0]
    return np.stack(frames)


def validate_polygons(path: str, points, counts, indices) -> None:
    if not np.all(np.isfinite(points)):
        raise SceneError(path, "points", "contains NaN or Inf")
    if np.any(counts < 3):
        face = int(np.nonzero(counts < 3)[0][0])
        raise SceneError(path, "faceVertexCounts", f"face {face} has {counts[face]} vertices (< 3)")
    if counts.sum() != len(indices):
        raise SceneError(
            path, "faceVertexCounts", f"counts sum to {counts.sum()} but faceVertexIndices has {len(indices)}"
        )
    if len(indices) and (indices.min() < 0 or indices.max() >= len(points)):
        raise SceneError(
            path,
            "faceVertexIndices",
            f"index out of range [0, {len(points)}): min {indices.min()}, max {indices.max()}",
        )


def _record_shading(ctx: StageContext, prim, mesh) -> None:
    path = str(prim.GetPath())
    scheme = mesh.GetSubdivisionSchemeAttr()
    # Only an authored scheme is recorded: the fallback (catmullClark) on an exported polygon
    # mesh is almost never meant, and Hydra Storm draws both at refine level 0 (docs/conventions.md).
    if scheme.HasAuthoredValue() and scheme.Get() != UsdGeom.Tokens.none:
        ctx.approximate(
            "subdivision surface",
            path,
            f"subdivisionScheme {scheme.Get()!r} rendered at refine level 0 (control cage), triangulated",
            "subdivisionScheme",
        )
    normals = UsdGeom.PrimvarsAPI(prim).GetPrimvar("normals")
    if mesh.GetNormalsAttr().HasAuthoredValue() or (normals and normals.HasAuthoredValue()):
        ctx.approximate(
            "authored normals", path, "geometric normals used (authored normals are not used for shading)", "normals"
        )


def load_mesh(ctx: StageContext, prim, points=None, to_world=None) -> list[Mesh]:
    """A UsdGeom.Mesh -> one IR mesh per bound material (GeomSubsets), empty if nothing renders.
    points/to_world: overrides (skinned points (F, N, 3) and their skeleton's transform)."""
    poly = read_polygons(ctx, prim, points)
    return [] if poly is None else build_meshes(ctx, prim, poly, to_world)


def build_meshes(ctx: StageContext, prim, poly: Polygons, to_world=None) -> list[Mesh]:
    path = str(prim.GetPath())
    bad = nonplanar_faces(poly.points, poly.counts, poly.indices, poly.faces)
    if len(bad):
        ctx.approximate(
            "non-planar polygons",
            path,
            "non-planar polygons triangulated by ear clipping on their Newell plane",
            "faceVertexIndices",
            count=len(bad),
        )
    tri = triangulate(poly.points, poly.counts, poly.indices, poly.faces)
    to_world = ctx.to_world(prim) if to_world is None else to_world
    meshes = []
    for group_path, group_prim, selected in _material_groups(ctx, prim, poly, tri):
        look = _look(ctx, group_prim)
        sub = Triangulation(tri.corners[selected], tri.faces[selected]) if selected is not None else tri
        if len(sub.faces):
            meshes.append(_assemble(ctx, prim, group_path, poly, sub, look, to_world))
    return meshes


def _look(ctx: StageContext, prim) -> Look:
    material, _ = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
    return material_look(ctx, material) if material else no_material_look()


def _material_groups(ctx: StageContext, prim, poly: Polygons, tri: Triangulation):
    """(IR mesh path, prim whose binding applies, triangle mask or None for all)."""
    subsets = []
    for subset in UsdShade.MaterialBindingAPI(prim).GetMaterialBindSubsets():
        if subset.GetElementTypeAttr().Get() == UsdGeom.Tokens.face:
            subsets.append(subset)
        else:  # only face subsets can carry a material (the schema's rule)
            ctx.approximate(
                "non-face material subset",
                str(subset.GetPath()),
                "a materialBind subset of non-face elements is ignored",
                "elementType",
            )
    if not subsets:
        yield str(prim.GetPath()), prim, None
        return
    label = np.full(len(poly.counts), -1, np.int64)
    for g, subset in enumerate(subsets):
        faces = np.asarray(subset.GetIndicesAttr().Get(ctx.t0) or [], np.int64)
        if len(faces) and (faces.min() < 0 or faces.max() >= len(poly.counts)):
            raise SceneError(
                str(subset.GetPath()),
                "indices",
                f"face index out of range [0, {len(poly.counts)}): min {faces.min()}, max {faces.max()}",
            )
        free = faces[label[faces] < 0]  # overlapping subsets: the first one binds a face
        label[free] = g
    tri_label = label[tri.faces]
    for g, subset in enumerate(subsets):
        yield str(subset.GetPath()), subset.GetPrim(), tri_label == g
    yield str(prim.GetPath()), prim, tri_label < 0


def _assemble(ctx: StageContext, prim, path: str, poly: Polygons, tri: Triangulation, look: Look, to_world) -> Mesh:
    vertices = poly.indices[tri.corners]
    used = np.zeros(len(poly.points), bool)
    used[vertices] = True
    if used.all():
        positions, indices = poly.points, vertices
    else:  # a subset's piece keeps only its own points (O(N), no sort)
        remap = np.cumsum(used) - 1
        positions, indices = poly.points[used], remap[vertices]
    frames = None if poly.frames is None else poly.frames if used.all() else poly.frames[:, used]
    mesh = Mesh(
        path,
        positions.astype(np.float32),
        indices.astype(np.uint32),
        to_world,
        look.albedo.copy(),
        look.emission.copy(),
        left_handed=poly.left_handed,
        points_per_frame=None if frames is None else frames.astype(np.float32),
    )
    if look.texture is not None:
        uvs = corner_values(ctx, prim, look.uv_primvar, poly, tri, 2)
        if uvs is None or uvs.ndim == 1:
            ctx.approximate(
                "texture without coordinates",
                str(prim.GetPath()),
                f"no per-corner primvars:{look.uv_primvar}: the texture's mean colour is used",
                f"primvars:{look.uv_primvar}",
            )
            mesh.albedo = ctx.textures[look.texture].pixels.reshape(-1, 3).mean(0).astype(np.float64)
        else:
            if not look.uv_from_reader:
                ctx.approximate(
                    "texture coordinates assumed",
                    str(prim.GetPath()),
                    "a texture's st not wired to a primvar reader: primvars:st is used",
                    "primvars:st",
                )
            mesh.uvs, mesh.albedo_texture = uvs.astype(np.float32), look.texture
    elif look.albedo_primvar:
        colours = corner_values(ctx, prim, look.albedo_primvar, poly, tri, 3)
        name = f"primvars:{look.albedo_primvar}"
        if colours is not None and colours.ndim == 1:
            mesh.albedo = check_colour(str(prim.GetPath()), name, colours, DEFAULT_ALBEDO)
        elif colours is not None:
            if not np.all(np.isfinite(colours)) or np.any(colours < 0):
                raise SceneError(str(prim.GetPath()), name, "colours must be finite and >= 0")
            mesh.corner_albedo = colours.astype(np.float32)
    if look.emission_texture is not None:
        _emission_texture(ctx, prim, poly, tri, look, mesh)
    return mesh


def _emission_texture(ctx: StageContext, prim, poly: Polygons, tri: Triangulation, look: Look, mesh: Mesh) -> None:
    """A textured emitter on the mesh's uvs (one uv set a mesh: the albedo texture's if both)."""
    path = str(prim.GetPath())
    assert look.emission_texture is not None
    texture = ctx.textures[look.emission_texture]
    if mesh.uvs is not None:
        if look.uv_primvar != look.emission_uv_primvar:
            ctx.approximate(
                "emissive texture coordinates",
                path,
                f"the emissive texture reads primvars:{look.uv_primvar} (the albedo texture's), not its own",
                f"primvars:{look.emission_uv_primvar}",
            )
        mesh.emission_texture = look.emission_texture
        return
    uvs = corner_values(ctx, prim, look.emission_uv_primvar, poly, tri, 2)
    if uvs is None or uvs.ndim == 1:
        ctx.approximate(
            "emissive texture without coordinates",
            path,
            f"no per-corner primvars:{look.emission_uv_primvar}: the emissive texture's mean colour is emitted",
            f"primvars:{look.emission_uv_primvar}",
        )
        mesh.emission = texture.pixels.reshape(-1, 3).mean(0).astype(np.float64)
        return
    mesh.uvs, mesh.emission_texture = uvs.astype(np.float32), look.emission_texture


def corner_values(
    ctx: StageContext, prim, name: str, poly: Polygons, tri: Triangulation, width: int
) -> np.ndarray | None:
    """A primvar per triangle corner (T, 3, width), or (width,) when constant; None if absent.
    Indexed primvars are flattened; every interpolation maps through the triangulation."""
    pv = UsdGeom.PrimvarsAPI(prim).GetPrimvar(name)
    path = str(prim.GetPath())
    if not pv or not pv.HasAuthoredValue():
        return None
    raw = ctx.first_frame_value(prim, pv.GetAttr(), f"primvars:{name}")
    values = np.asarray(raw if raw is not None else [], np.float64)
    if values.size == 0:
        return None
    if values.size % width != 0:
        raise SceneError(path, f"primvars:{name}", f"expected {width} components per value")
    values = values.reshape(-1, width)
    if pv.IsIndexed():
        index = np.asarray(pv.GetIndices(ctx.t0), np.int64)
        if len(index) and (index.min() < 0 or index.max() >= len(values)):
            raise SceneError(path, f"primvars:{name}:indices", f"index out of range [0, {len(values)})")
        values = values[index]
    interp = pv.GetInterpolation()
    expected = {
        "constant": 1,
        "uniform": len(poly.counts),
        "vertex": len(poly.points),
        "varying": len(poly.points),
        "faceVarying": len(poly.indices),
    }.get(interp)
    if expected is None:
        raise SceneError(path, f"primvars:{name}", f"interpolation {interp!r} is not supported")
    if len(values) < expected:
        raise SceneError(
            path, f"primvars:{name}", f"{len(values)} values for {interp} interpolation, expected {expected}"
        )
    if interp == "constant":
        return values[0]
    if interp == "uniform":
        return np.repeat(values[tri.faces][:, None, :], 3, axis=1)
    if interp == "faceVarying":
        return values[tri.corners]
    return values[poly.indices[tri.corners]]
