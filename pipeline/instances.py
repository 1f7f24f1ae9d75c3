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
