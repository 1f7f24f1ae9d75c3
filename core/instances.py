"""Instance tables expanded to copies, for a backend that cannot instance (and for tests that
compare an instanced scene with its copies): the same image, more memory."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .ir import Mesh, Scene


def instance_meshes(scene: Scene) -> list[Mesh]:
    """One IR mesh per instance row, in table order (the order the native backends number
    instanced objects in, after scene.meshes), sharing its prototype's arrays."""
    out = []
    for table in scene.instances:
        world = np.broadcast_to(table.to_world, (scene.frames,) + table.to_world.shape[1:])
        for k, p in enumerate(table.prototype):
            proto = scene.prototypes[p]
            out.append(replace(proto, path=f"{proto.path}#{table.path}#{k}", to_world=np.array(world[:, k])))
    return out


def expand_instances(scene: Scene) -> Scene:
    """The scene with every instance a mesh of its own and no prototypes or tables left."""
    if not scene.instances:
        return scene
    return replace(scene, meshes=scene.meshes + instance_meshes(scene), prototypes=[], instances=[])


def copies_note(backend: str, tables: list[tuple[str, int]], what: str | None = None) -> dict | None:
    """The record a backend that expands instance tables adds to its render.json's
    approximations: a note (the image is the one instancing gives), per instancer prim.
    tables: (instancer path, rows) per table; backend: its name (and traversal)."""
    if not tables:
        return None
    prims = list(dict.fromkeys(path for path, _ in tables))
    return {
        "kind": f"{backend}: instances expanded to copies",
        "prims": prims,
        "count": int(sum(rows for _, rows in tables)),
        "note": True,
        "what": what
        or f"{backend} does not instance: each PointInstancer row is a copy of its prototype (the same image)",
    }


def scene_tables(scene: Scene) -> list[tuple[str, int]]:
    return [(t.path, len(t.prototype)) for t in scene.instances]


def header_tables(header: dict) -> list[tuple[str, int]]:
    """The same from an interchange header (core.interchange), without reading scene.bin."""
    return [(t["path"], int(header["buffers"][t["prototype"]]["shape"][0])) for t in header.get("instances", [])]


def instancing_summary(scene: Scene, backends: dict[str, str]) -> str | None:
    """One line for `scenes check`: how many instances of how many prototype meshes, and which
    backend instances them and which copies them (backends: name -> Renderer.instancing)."""
    if not scene.instances:
        return None
    by = {kind: sorted(n for n, k in backends.items() if k == kind) for kind in ("instanced", "copies")}
    how = "; ".join(f"{', '.join(names)} {kind}" for kind, names in by.items() if names)
    return (
        f"instancing: {scene.instance_count} instance(s) of {len(scene.prototypes)} prototype mesh(es) "
        f"in {len(scene.instances)} table(s): {how or 'no backend'} (emissive prototypes always copied)"
    )
