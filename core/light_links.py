"""UsdLux light linking as the backends read it: each light whose `collection:lightLink`
restricts it is a link group (1..MAX_GROUPS; 0: the light illuminates every surface), carried in
its emitter record's `link_group` field, and each mesh a bitmask of the groups that illuminate it
(bit g - 1 for group g). A backend zeroes f (and so p_hat) of a light sample from group g at a
surface whose mesh lacks bit g - 1: the source pdf is unchanged (the pick weights stay the
lights' powers), so the estimate stays unbiased and a linked light's candidates at unlinked
surfaces are simply empty."""

from __future__ import annotations

from .ir import Mesh, Scene

MAX_GROUPS = 23  # the bits of a mesh's mask: below a float's exponent, as the GPU holds them in a float


def mesh_key(path: str) -> str:
    """The prim path a mesh's light links are decided by (copies `PRIM#...` share their prim's)."""
    return path.split("#", 1)[0]


def light_groups(scene: Scene) -> list[int]:
    """Each light's link group, in scene.lights order."""
    out, next_group = [], 1
    for light in scene.lights:
        if light.light_link is None:
            out.append(0)
        else:
            out.append(next_group)
            next_group += 1
    return out


def mesh_mask(scene: Scene, mesh: Mesh, groups: list[int] | None = None) -> int:
    """The bitmask of the link groups that illuminate `mesh`."""
    groups = light_groups(scene) if groups is None else groups
    key, mask = mesh_key(mesh.path), 0
    for light, group in zip(scene.lights, groups):
        if group and light.light_link is not None and key in light.light_link:
            mask |= 1 << (group - 1)
    return mask


def linked(scene: Scene) -> bool:
    return any(light.light_link is not None for light in scene.lights)
