"""How much of the first frame's image shows a surface: a coarse grid of primary rays
(pipeline/camera_rays.py's definition) against every placed mesh, so a camera that sees nothing
(a stage in centimetres framed by a camera in metres, a camera looking away) is said before a
batch renders black frames. Exact ray-triangle tests (Moller-Trumbore), meshes culled by their
bounds; it stops as soon as enough rays hit."""

from __future__ import annotations

import numpy as np

from core.emitters import scene_bounds
from core.ir import Mesh, Scene

from .camera_rays import primary_rays

GRID = (32, 18)  # rays across and down the image
MIN_SHARE = 0.01  # below this share of rays on a surface, the view is said to see no geometry
_CHUNK = 512  # triangles a step (rays x chunk pairs stay a few MB)


def grid_rays(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """(origins (R, 3), unit directions (R, 3)) of the grid's rays at frame 0."""
    w, h = scene.resolution
    gx = (np.arange(GRID[0]) + 0.5) / GRID[0] * w - 0.5
    gy = (np.arange(GRID[1]) + 0.5) / GRID[1] * h - 0.5
    px, py = np.meshgrid(gx, gy)
    return primary_rays(scene, 0, px.ravel(), py.ravel())


def _box_hit(o: np.ndarray, d: np.ndarray, lo: np.ndarray, hi: np.ndarray, near: float, far: float) -> np.ndarray:
    """(R,) whether each ray (origins o, directions d) meets the box within [near, far]."""
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        t0, t1 = (lo - o) * inv, (hi - o) * inv
    tmin = np.nanmax(np.minimum(t0, t1), axis=1)
    tmax = np.nanmin(np.maximum(t0, t1), axis=1)
    return (tmax >= np.maximum(tmin, near)) & (tmin <= far)


def _triangle_hits(o, d, tri: np.ndarray, near: float, far: float, enough: int) -> np.ndarray:
    """(R,) whether each ray hits any of the (T, 3, 3) triangles within [near, far] (it may stop
    once `enough` rays hit)."""
    hit = np.zeros(len(d), bool)
    for start in range(0, len(tri), _CHUNK):
        if hit.sum() >= enough:
            break
        v0, v1, v2 = (tri[start : start + _CHUNK, k] for k in range(3))
        e1, e2 = v1 - v0, v2 - v0
        p = np.cross(d[:, None, :], e2[None])  # (R, T, 3)
        det = np.einsum("rtk,tk->rt", p, e1)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / det
            s = o[:, None, :] - v0[None]  # (R, T, 3): every ray its own origin (orthographic)
            u = np.einsum("rtk,rtk->rt", p, s) * inv
            q = np.cross(s, e1[None])  # (R, T, 3)
            v = np.einsum("rk,rtk->rt", d, q) * inv
            t = np.einsum("tk,rtk->rt", e2, q) * inv
            ok = (np.abs(det) > 1e-20) & (u >= 0) & (v >= 0) & (u + v <= 1) & (t >= near) & (t <= far)
        hit |= ok.any(axis=1)
    return hit


def surface_share(scene: Scene) -> float:
    """The share of the grid's primary rays that hit a placed mesh at frame 0 (instanced
    geometry counts as seen wherever its bounds are: it is not traced here)."""
    o, d = grid_rays(scene)
    near, far = scene.camera.near, scene.camera.far
    hit = np.zeros(len(d), bool)
    enough = int(np.ceil(MIN_SHARE * len(d)))
    boxes: list[tuple[np.ndarray, np.ndarray, Mesh | None]] = [
        (m.world_positions(0).min(0), m.world_positions(0).max(0), m) for m in scene.meshes
    ]
    boxes += [(lo, hi, None) for lo, hi in _instance_boxes(scene)]
    for lo, hi, mesh in boxes:
        candidates = ~hit & _box_hit(o, d, lo, hi, near, far)
        if not candidates.any():
            continue
        if mesh is None:
            hit |= candidates
        else:
            world = mesh.world_positions(0)
            tri = world[mesh.indices.astype(np.int64)]
            hit[candidates] = _triangle_hits(o[candidates], d[candidates], tri, near, far, enough - int(hit.sum()))
        if hit.sum() >= enough:
            break
    return float(hit.mean())


def _instance_boxes(scene: Scene):
    if scene.instances:  # the whole scene's box: instanced geometry is not traced here
        yield scene_bounds(scene, 0)
