"""UsdGeom.PointInstancer -> copies of its prototypes' IR meshes, one per visible instance.

Each copy shares its prototype mesh's arrays and gets the transform
    to_world(instancer) @ instance transform (protoIndices, positions, orientations, scales,
    the prototype root's own xform: USD's ComputeInstanceTransformsAtTime) @ mesh-in-prototype
per frame. invisibleIds / inactiveIds at the first frame select the instances. Recorded as
"instanced by copying" (the backends build one BVH over the copies).
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np
from pxr import Usd, UsdGeom

from .ir import Mesh, SceneError
from .usd_stage import StageContext


def load_point_instancer(ctx: StageContext, prim,
                         load_subtree: Callable[[StageContext, Usd.Prim], list[Mesh]]) -> list[Mesh]:
    path = str(prim.GetPath())
    pi = UsdGeom.PointInstancer(prim)
    targets = pi.GetPrototypesRel().GetTargets()
    proto_index = np.asarray(ctx.first_frame_value(prim, pi.GetProtoIndicesAttr(), "protoIndices")
                             or [], np.int64)
    if len(proto_index) and (proto_index.min() < 0 or proto_index.max() >= len(targets)):
        raise SceneError(path, "protoIndices", f"index out of range [0, {len(targets)}): "
                         f"min {proto_index.min()}, max {proto_index.max()}")
    instances = _instance_transforms(ctx, prim, pi, len(proto_index))        # (F, N, 4, 4)
    mask = np.asarray(pi.ComputeMaskAtTime(ctx.t0) or [True] * len(proto_index), bool)
    if not np.all(np.isfinite(instances)):
        raise SceneError(path, "positions", "instance transforms are not finite")
    base = ctx.to_world(prim)                                                # (F, 4, 4)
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
            relative = root_inv @ mesh.to_world                             # (F, 4, 4)
            world = np.einsum("fab,fnbc,fcd->fnad", base, instances[:, chosen], relative)
            for k, i in enumerate(chosen):
                copy = Mesh(f"{mesh.path}#{i}", mesh.positions, mesh.indices, world[:, k],
                            mesh.albedo, mesh.emission, mesh.left_handed, mesh.corner_albedo,
                            mesh.uvs, mesh.albedo_texture)
                out.append(copy)
    visible = int(mask.sum())
    if visible:
        ctx.approximate("point instancer", path, "PointInstancer instances rendered as copies of "
                        "their prototypes (instanced by copying)", "prototypes", count=visible)
    return out


def _instance_transforms(ctx: StageContext, prim, pi, count: int) -> np.ndarray:
    frames = np.empty((len(ctx.times), count, 4, 4))
    for f, t in enumerate(ctx.times):
        xforms = pi.ComputeInstanceTransformsAtTime(t, t, UsdGeom.PointInstancer.IncludeProtoXform,
                                                    UsdGeom.PointInstancer.IgnoreMask)
        m = np.asarray(xforms, np.float64).reshape(-1, 4, 4)
        if len(m) != count:
            raise SceneError(str(prim.GetPath()), "positions", f"frame {f}: {len(m)} instance "
                             f"transforms for {count} protoIndices (the count may not change)")
        frames[f] = np.swapaxes(m, 1, 2)          # Gf row-vector -> column-vector
    return frames
