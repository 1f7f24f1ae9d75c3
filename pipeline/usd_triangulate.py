"""Polygons of any size -> triangles, vectorised over faces of equal vertex count.

Triangles and quads take a closed-form path; larger polygons are ear-clipped on the plane of
their Newell normal, all polygons of one size at once (one clipped ear per polygon per step).
Every triangle keeps the authored winding and says which face and which face-vertex (corner,
the faceVarying index) each of its corners came from, so primvars of any interpolation follow.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

PLANARITY_TOLERANCE = 1e-4              # relative to the polygon's diameter
_EAR_CHUNK = 4096                       # polygons clipped together (bounds the (P, k, k) tests)


@dataclass
class Triangulation:
    corners: np.ndarray                 # (T, 3) int64 face-vertex positions (faceVarying index)
    faces: np.ndarray                   # (T,) int64 source face of each triangle

    def vertices(self, indices: np.ndarray) -> np.ndarray:
        """(T, 3) point indices, given faceVertexIndices."""
        return indices[self.corners]


def face_starts(counts: np.ndarray) -> np.ndarray:
    return np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)


def newell_normals(ring: np.ndarray) -> np.ndarray:
    """(P, k, 3) polygon rings -> (P, 3) Newell normals (length = twice the area if planar)."""
    nxt = np.roll(ring, -1, axis=1)
    return np.stack([np.sum((ring[..., 1] - nxt[..., 1]) * (ring[..., 2] + nxt[..., 2]), 1),
                     np.sum((ring[..., 2] - nxt[..., 2]) * (ring[..., 0] + nxt[..., 0]), 1),
                     np.sum((ring[..., 0] - nxt[..., 0]) * (ring[..., 1] + nxt[..., 1]), 1)], 1)


def nonplanar_faces(points: np.ndarray, counts: np.ndarray, indices: np.ndarray,
                    faces: np.ndarray | None = None) -> np.ndarray:
    """Face numbers (of `faces`, default all) of polygons (> 3 vertices) off their Newell plane
    by more than PLANARITY_TOLERANCE times their diameter."""
    starts = face_starts(counts)
    faces = np.arange(len(counts)) if faces is None else faces
    bad = []
    for k in np.unique(counts[faces]):
        if k <= 3:
            continue
        group = faces[counts[faces] == k]
        for lo in range(0, len(group), _EAR_CHUNK):
            chunk = group[lo:lo + _EAR_CHUNK]
            ring = points[indices[starts[chunk][:, None] + np.arange(k)]]       # (P, k, 3)
            normal = newell_normals(ring)
            length = np.linalg.norm(normal, axis=1)
            lo_b, hi_b = ring.min(axis=1), ring.max(axis=1)
            diameter = np.linalg.norm(hi_b - lo_b, axis=1)    # bounding-box diagonal
            ok = length > 0                   # zero-area polygons are degenerate, not non-planar
            centre = ring.mean(axis=1, keepdims=True)
            dist = np.zeros(len(chunk))
            dist[ok] = np.max(np.abs(np.einsum("pkc,pc->pk", ring[ok] - centre[ok],
                                               normal[ok] / length[ok, None])), axis=1)
            bad.append(chunk[dist > PLANARITY_TOLERANCE * diameter])
    return np.sort(np.concatenate(bad)) if bad else np.zeros(0, np.int64)


def triangulate(points: np.ndarray, counts: np.ndarray, indices: np.ndarray,
                faces: np.ndarray | None = None) -> Triangulation:
    """Triangles of the polygons `faces` (default: all), in face order."""
    points = np.asarray(points, dtype=np.float64)
    starts = face_starts(counts)
    faces = np.arange(len(counts)) if faces is None else np.asarray(faces, dtype=np.int64)
    parts_c, parts_f = [], []
    for k in np.unique(counts[faces]):
        group = faces[counts[faces] == k]
        base = starts[group][:, None] + np.arange(k)                              # (P, k)
        if k == 3:
            local = np.zeros((len(group), 1, 3), np.int64) + np.arange(3)
        elif k == 4:
            local = _quads(points[indices[base]])
        else:
            local = np.concatenate([_ear_clip(points[indices[base[lo:lo + _EAR_CHUNK]]])
                                    for lo in range(0, len(group), _EAR_CHUNK)])
        parts_c.append(np.take_along_axis(base[:, None, :].repeat(local.shape[1], 1), local, 2)
                       .reshape(-1, 3))
        parts_f.append(np.repeat(group, local.shape[1]))
    if not parts_c:
        return Triangulation(np.zeros((0, 3), np.int64), np.zeros(0, np.int64))
    corners, tri_faces = np.concatenate(parts_c), np.concatenate(parts_f)
    if len(parts_c) == 1 and np.all(np.diff(faces) >= 0):
        return Triangulation(corners, tri_faces)
    order = np.argsort(tri_faces, kind="stable")             # face order, as authored
    return Triangulation(corners[order], tri_faces[order])


def _quads(ring: np.ndarray) -> np.ndarray:
    """(P, 4, 3) -> (P, 2, 3) local corners: split along the diagonal through a reflex vertex
    (a concave quad has at most one), else 0-2."""
    r0, r1, r2, r3 = (ring[:, i] for i in range(4))
    normal = _cross3(r2 - r0, r3 - r1)            # a quad's Newell normal: its diagonals' cross
    turn1 = np.einsum("pc,pc->p", _cross3(r1 - r0, r2 - r1), normal)
    turn3 = np.einsum("pc,pc->p", _cross3(r3 - r2, r0 - r3), normal)
    use_13 = (turn1 < 0) | (turn3 < 0)
    out = np.empty((len(ring), 2, 3), np.int64)
    out[:] = [[0, 1, 2], [0, 2, 3]]
    out[use_13] = [[1, 2, 3], [1, 3, 0]]
    return out


def _project(ring: np.ndarray) -> np.ndarray:
    """(P, k, 3) -> (P, k, 2) coordinates in the Newell plane, counter-clockwise about it."""
    normal = newell_normals(ring)
    length = np.linalg.norm(normal, axis=1)
    normal = np.where(length[:, None] > 0, normal / np.maximum(length, 1e-300)[:, None], [0, 0, 1])
    helper = np.where(np.abs(normal[:, :1]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]])
    u = np.cross(helper, normal)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(normal, u)
    rel = ring - ring.mean(axis=1, keepdims=True)
    return np.stack([np.einsum("pkc,pc->pk", rel, u), np.einsum("pkc,pc->pk", rel, v)], -1)


def _ear_clip(ring: np.ndarray) -> np.ndarray:
    """(P, k, 3) -> (P, k-2, 3) local corners by ear clipping in the Newell plane.

    Each step clips, per polygon, its first convex vertex whose triangle holds no other
    remaining vertex. A polygon with no such ear (self-intersecting, degenerate) clips its
    first remaining vertex, as a fan would: still k-2 triangles covering the ring.
    """
    P, k = ring.shape[:2]
    xy = _project(ring)
    scale = np.abs(xy).max(axis=(1, 2)) + 1e-300
    eps = 1e-12 * scale[:, None] ** 2
    rows = np.arange(P)[:, None]
    nxt = np.tile(np.roll(np.arange(k), -1), (P, 1))
    prv = np.tile(np.roll(np.arange(k), 1), (P, 1))
    alive = np.ones((P, k), bool)
    out = np.empty((P, k - 2, 3), np.int64)
    for step in range(k - 3):
        a, c = prv, nxt                                         # (P, k) neighbours of each vertex
        pa, pb, pc = xy[rows, a], xy, xy[rows, c]
        convex = _cross(pb - pa, pc - pb) > eps
        # any other live vertex inside (or on) triangle (a, b, c)? (P, k_b, k_j)
        q = xy[:, None, :, :]
        d1 = _cross(pb[:, :, None] - pa[:, :, None], q - pa[:, :, None])
        d2 = _cross(pc[:, :, None] - pb[:, :, None], q - pb[:, :, None])
        d3 = _cross(pa[:, :, None] - pc[:, :, None], q - pc[:, :, None])
        inside = (d1 >= -eps[..., None]) & (d2 >= -eps[..., None]) & (d3 >= -eps[..., None])
        j = np.arange(k)
        other = alive[:, None, :] & (j[None, None, :] != j[None, :, None]) \
            & (j[None, None, :] != a[:, :, None]) & (j[None, None, :] != c[:, :, None])
        ear = alive & convex & ~np.any(inside & other, axis=2)
        pick = np.where(ear.any(axis=1), np.argmax(ear, axis=1), np.argmax(alive, axis=1))
        pa_i, pc_i = a[np.arange(P), pick], c[np.arange(P), pick]
        out[:, step] = np.stack([pa_i, pick, pc_i], 1)
        alive[np.arange(P), pick] = False
        nxt[np.arange(P), pa_i] = pc_i
        prv[np.arange(P), pc_i] = pa_i
    first = np.argmax(alive, axis=1)
    out[:, k - 3] = np.stack([prv[np.arange(P), first], first, nxt[np.arange(P), first]], 1)
    return out


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def _cross3(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.stack([u[:, 1] * v[:, 2] - u[:, 2] * v[:, 1], u[:, 2] * v[:, 0] - u[:, 0] * v[:, 2],
                     u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]], 1)
