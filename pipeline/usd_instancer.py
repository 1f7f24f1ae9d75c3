"""UsdGeom.PointInstancer -> copies of its prototypes' IR meshes, one per visible instance.

Each copy is placed by
    to_world(instancer) @ instance transform (protoIndices, positions, orientations, scales,
    the prototype root's own xform: USD's ComputeInstanceTransformsAtTime) @ mesh-in-prototype
per frame. Copies that do not move relative to the instancer are baked into one IR mesh per
prototype mesh (path `MESH#instances`); moving ones are one IR mesh each (`MESH#INDEX`),
sharing the prototype's arrays. invisibleIds / inactiveIds at the first frame select the instances. Recorded as
"instanced by copying" (the backends build one BVH over the copies).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from pxr import Usd, UsdGeom

from .ir import Mesh, SceneError
from .usd_stage import StageContext


def load_point_instancer(
    ctx: StageContext, prim, load_subtree: Callable[[StageContext, Usd.Prim], list[Mesh]]
) -> list[Mesh]:
    path = str(prim.GetPath())
    pi = UsdGeom.PointInstancer(prim)
    targets = pi.GetPrototypesRel().GetTargets()
    proto_index = np.asarray(ctx.first_frame_value(prim, pi.GetProtoIndicesAttr(), "protoIndices") or [], np.int64)
    if len(proto_index) and (proto_index.min() < 0 or proto_index.max() >= len(targets)):
        raise SceneError(
            path,
            "protoIndices",
            f"index out of range [0, {len(targets)}): min {proto_index.min()}, max {proto_index.max()}",
        )
    instances = _instance_transforms(ctx, prim, pi, len(proto_index))  # (F, N, 4, 4)
    mask = np.asarray(pi.ComputeMaskAtTime(ctx.t0) or [True] * len(proto_index), bool)
    if not np.all(np.isfinite(instances)):
        raise SceneError(path, "positions", "instance transforms are not finite")
    base = ctx.to_world(prim)  # (F, 4, 4)
    out: list[Mesh] = []
    for p, target in enumerate(targets):
        proto = ctx.stage.GetPrimAtPath(target)
        if not proto:
            raise SceneError(path, "prototypes", f"target {target} does not exist")
        chosen = np.nonzero((proto_index == p) & mask)[0]
        if not len(chosen):
            continue
        root_inv = np.linalg.inv(ctx.to_world(proto))
        for mesh in load_subtree(ctx, proto):
            relative = root_inv @ mesh.to_world  # (F, 4, 4)
            local = np.einsum("fnbc,fcd->fnbd", instances[:, chosen], relative)
            if np.allclose(local, local[:1]):
                out.append(_baked_copies(mesh, local[0], base))
                continue
            world = np.einsum("fab,fnbd->fnad", base, local)
            for k, i in enumerate(chosen):
                out.append(
                    Mesh(
                        f"{mesh.path}#{i}",
                        mesh.positions,
                        mesh.indices,
                        world[:, k],
                        mesh.albedo,
                        mesh.emission,
                        mesh.left_handed,
                        mesh.corner_albedo,
                        mesh.uvs,
                        mesh.albedo_texture,
                        emission_texture=mesh.emission_texture,
                        points_per_frame=mesh.points_per_frame,  # a deforming prototype, shared
                    )
                )
    visible = int(mask.sum())
    if visible:
        ctx.approximate(
            "point instancer",
            path,
            "PointInstancer instances rendered as copies of their prototypes (instanced by copying)",
            "prototypes",
            count=visible,
        )
    return out


def _baked_copies(mesh: Mesh, local: np.ndarray, base: np.ndarray) -> Mesh:
    """Instances that do not move relative to the instancer: their copies baked into one IR mesh
    (one buffer, not one mesh per instance: 100k instances stay one interchange entry), moved by
    the instancer's own transform."""
    n, v = len(local), len(mesh.positions)
    p = mesh.positions.astype(np.float64)
    positions = np.einsum("nab,vb->nva", local[:, :3, :3], p) + local[:, None, :3, 3]
    indices = (mesh.indices.astype(np.int64)[None] + v * np.arange(n)[:, None, None]).reshape(-1, 3)
    if len(positions.reshape(-1, 3)) > np.iinfo(np.uint32).max:
        raise SceneError(mesh.path, "positions", f"{n} instances exceed 2^32 vertices")
    tile = lambda a: None if a is None else np.tile(a, (n,) + (1,) * (a.ndim - 1))  # noqa: E731
    frames = None
    if mesh.points_per_frame is not None:  # a deforming prototype: every copy deforms with it
        p = mesh.points_per_frame.astype(np.float64)
        frames = np.einsum("nab,fvb->fnva", local[:, :3, :3], p) + local[None, :, None, :3, 3]
        frames = frames.reshape(len(p), -1, 3).astype(np.float32)
    return Mesh(
        f"{mesh.path}#instances",
        positions.reshape(-1, 3).astype(np.float32),
        indices.astype(np.uint32),
        base,
        mesh.albedo,
        mesh.emission,
        mesh.left_handed,
        tile(mesh.corner_albedo),
        tile(mesh.uvs),
        mesh.albedo_texture,
        emission_texture=mesh.emission_texture,
        points_per_frame=frames,
    )


def _instance_transforms(ctx: StageContext, prim, pi, count: int) -> np.ndarray:
    frames = np.empty((len(ctx.times), count, 4, 4))
    for f, t in enumerate(ctx.times):
        xforms = pi.ComputeInstanceTransformsAtTime(
            t, t, UsdGeom.PointInstancer.IncludeProtoXform, UsdGeom.PointInstancer.IgnoreMask
        )
        m = np.asarray(xforms, np.float64).reshape(-1, 4, 4)
        if len(m) != count:
            raise SceneError(
                str(prim.GetPath()),
                "positions",
                f"frame {f}: {len(m)} instance transforms for {count} protoIndices (the count may not change)",
            )
        frames[f] = np.swapaxes(m, 1, 2)  # Gf row-vector -> column-vector
    return frames
