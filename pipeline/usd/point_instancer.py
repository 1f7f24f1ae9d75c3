"""UsdGeom.PointInstancer -> prototypes stored once plus instance tables (Scene.prototypes,
Scene.instances), or copies of the prototypes' IR meshes where instancing is not possible.

Each instance of a prototype mesh is placed by
    to_world(instancer) @ instance transform (protoIndices, positions, orientations, scales,
    the prototype root's own xform: USD's ComputeInstanceTransformsAtTime) @ mesh-in-prototype
per frame, all of it numpy over the instances (100k instances load in about a second).
invisibleIds / inactiveIds at the first frame select the instances.

Instanced (exact, a note in Scene.approximations): non-emissive prototype meshes of a top-level
PointInstancer. Its rows go into at most two tables: one static ((1, N) transforms), one with a
transform per frame for the instances that move.
Copied (exact, a note): emissive prototype meshes (every emissive world triangle is its own
emitter record, built per world triangle by core.emitters) and everything under a nested
PointInstancer (the outer one instances the inner one's copies). Copies that do not move relative
to the instancer are baked into one IR mesh per prototype mesh (path `MESH#instances`); moving
ones are one IR mesh each (`MESH#INDEX`), sharing the prototype's arrays.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np
from pxr import Usd, UsdGeom

from core.ir import Instances, Light, Mesh, SceneError

from .stage import StageContext

_OUTPUT = "point instancer output"  # StageContext.cache key: (prototypes, instance tables)
_LIGHTS = "point instancer lights"  # StageContext.cache key: the instanced lights' copies


def instanced_output(ctx: StageContext) -> tuple[list[Mesh], list[Instances]]:
    """The prototypes and instance tables the load's top-level PointInstancers made."""
    return ctx.cache.setdefault(_OUTPUT, ([], []))


def instanced_lights(ctx: StageContext) -> list[Light]:
    """Every instance of the lights found under PointInstancer prototypes (one IR light each)."""
    return ctx.cache.setdefault(_LIGHTS, [])


def load_point_instancer(
    ctx: StageContext,
    prim,
    load_subtree: Callable[[StageContext, Usd.Prim], list[Mesh]],
    instance: bool = True,
    load_lights: Callable[[StageContext, Usd.Prim], list[Light]] | None = None,
) -> list[Mesh]:
    """The instancer's copied meshes; with `instance`, its non-emissive prototype meshes go to
    instanced_output(ctx) instead of being copied."""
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
    rows: list[tuple[Mesh, np.ndarray]] = []  # (prototype mesh, its instances' (F, n, 4, 4) to_world)
    copied = 0
    for p, target in enumerate(targets):
        proto = ctx.stage.GetPrimAtPath(target)
        if not proto:
            raise SceneError(path, "prototypes", f"target {target} does not exist")
        chosen = np.nonzero((proto_index == p) & mask)[0]
        if not len(chosen):
            continue
        root_inv = np.linalg.inv(ctx.to_world(proto))
        if load_lights is not None:
            _instance_lights(ctx, path, load_lights(ctx, proto), root_inv, instances[:, chosen], base, chosen)
        for mesh in load_subtree(ctx, proto):
            relative = root_inv @ mesh.to_world  # (F, 4, 4)
            local = np.einsum("fnbc,fcd->fnbd", instances[:, chosen], relative)
            if instance and not np.any(mesh.emission > 0) and mesh.points_per_frame is None:
                rows.append((mesh, np.einsum("fab,fnbd->fnad", base, local)))
                continue
            copied += len(chosen)
            out += _copies(mesh, local, base, chosen)
    if rows:
        _add_tables(ctx, path, rows)
    instanced = sum(r.shape[1] for _, r in rows)
    if instanced:
        _note(
            ctx,
            "point instancer (instanced)",
            path,
            instanced,
            "non-emissive prototype meshes stored once, placed by an instance table (exact; "
            "backends that cannot instance expand the table to copies, the same image)",
        )
    if copied:
        _note(
            ctx,
            "point instancer (copied)",
            path,
            copied,
            "emissive, deforming or nested-instancer prototype meshes copied per instance (exact: every "
            "emissive world triangle is its own emitter record)",
        )
    return out


def _instance_lights(ctx: StageContext, path: str, lights, root_inv, local, base, chosen) -> None:
    """A copy of each prototype light per instance (`LIGHT#INDEX`), placed as meshes are."""
    for light in lights:
        world = np.einsum("fab,fnbc,fcd->fnad", base, local, root_inv @ light.to_world)
        instanced_lights(ctx).extend(
            replace(light, path=f"{light.path}#{i}", to_world=world[:, k]) for k, i in enumerate(chosen)
        )
    if lights:
        _note(
            ctx,
            "point instancer (lights)",
            path,
            len(lights) * len(chosen),
            "lights under PointInstancer prototypes: one light per instance (normalize uses the "
            "prototype's own area, not the instance's scale)",
        )


def _copies(mesh: Mesh, local: np.ndarray, base: np.ndarray, chosen: np.ndarray) -> list[Mesh]:
    if mesh.points_per_frame is None and np.allclose(local, local[:1]):
        return [_baked_copies(mesh, local[0], base)]
    world = np.einsum("fab,fnbd->fnad", base, local)
    return [replace(mesh, path=f"{mesh.path}#{i}", to_world=world[:, k]) for k, i in enumerate(chosen)]


def _add_tables(ctx: StageContext, path: str, rows: list[tuple[Mesh, np.ndarray]]) -> None:
    """One static table (instances whose world transform is the same at every frame) and one
    per-frame table (the others), each row naming its prototype mesh."""
    prototypes, tables = instanced_output(ctx)
    frames = len(ctx.times)
    identity = np.broadcast_to(np.eye(4), (frames, 4, 4)).copy()
    indices = []
    for mesh, xf in rows:
        indices.append(np.full(xf.shape[1], len(prototypes), np.int64))
        prototypes.append(replace(mesh, to_world=identity))
    index = np.concatenate(indices)  # (N,)
    world = np.concatenate([xf for _, xf in rows], axis=1)  # (F, N, 4, 4)
    still = np.all(np.isclose(world, world[:1]).reshape(frames, len(index), 16), axis=(0, 2))
    if still.any():
        tables.append(Instances(path, index[still], world[:1, still]))
    if not still.all():
        tables.append(Instances(path, index[~still], world[:, ~still]))


def _note(ctx: StageContext, kind: str, prim: str, count: int, what: str) -> None:
    """Exact, so a note (listed, not refused by --strict), counted per instance."""
    entry = ctx.approximations.setdefault(kind, {"kind": kind, "what": what, "prims": [], "count": 0, "note": True})
    if prim not in entry["prims"]:
        entry["prims"].append(prim)
    entry["count"] += count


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
