"""Polygons of any size -> triangles, vectorised over faces of equal vertex count.

Triangles and quads take a closed-form path; larger polygons are ear-clipped on the plane of
their Newell normal, all polygons of one size at once (one clipped ear per polygon per step).
Every triangle keeps the authored winding and says which face and which face-vertex (corner,
the faceVarying index) each of its corners came from, so primvars of any interpolation follow.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

PLANARITY_TOLERANCE = 1e-4  # relative to the polygon's diameter
_EAR_CHUNK = 4096  # polygons per planarity chunk
_EAR_CELLS = 2_000_000  # P * k bound of one ear-clipping chunk (memory)


@dataclass
class Triangulation:
    corners: np.ndarray  # (T, 3) int64 face-vertex positions (faceVarying index)
    faces: np.ndarray  # (T,) int64 source face of each triangle

    def vertices(self, indices: np.ndarray) -> np.ndarray:
        """(T, 3) point indices, given faceVertexIndices."""
        return indices[self.corners]


def face_starts(counts: np.ndarray) -> np.ndarray:
    return np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)


def newell_normals(ring: np.ndarray) -> np.ndarray:
    """(P, k, 3) polygon rings -> (P, 3) Newell normals (length = twice the area if planar)."""
    nxt = np.roll(ring, -1, axis=1)
    return np.stack(
        [
            np.sum((ring[..., 1] - nxt[..., 1]) * (ring[..., 2] + nxt[..., 2]), 1),
            np.sum((ring[..., 2] - nxt[..., 2]) * (ring[..., 0] + nxt[..., 0]), 1),
            np.sum((ring[..., 0] - nxt[..., 0]) * (ring[..., 1] + nxt[..., 1]), 1),
        ],
        1,
    )


def nonplanar_faces(
    points: np.ndarray, counts: np.ndarray, indices: np.ndarray, faces: np.ndarray | None = None
) -> np.ndarray:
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
            chunk = group[lo : lo + _EAR_CHUNK]
            ring = points[indices[starts[chunk][:, None] + np.arange(k)]]  # (P, k, 3)
            normal = newell_normals(ring)
            length = np.linalg.norm(normal, axis=1)
            lo_b, hi_b = ring.min(axis=1), ring.max(axis=1)
            diameter = np.linalg.norm(hi_b - lo_b, axis=1)  # bounding-box diagonal
            ok = length > 0  # zero-area polygons are degenerate, not non-planar
            centre = ring.mean(axis=1, keepdims=True)
            dist = np.zeros(len(chunk))
            dist[ok] = np.max(
                np.abs(np.einsum("pkc,pc->pk", ring[ok] - centre[ok], normal[ok] / length[ok, None])), axis=1
            )
            bad.append(chunk[dist > PLANARITY_TOLERANCE * diameter])
    return np.sort(np.concatenate(bad)) if bad else np.zeros(0, np.int64)


def triangulate(
    points: np.ndarray, counts: np.ndarray, indices: np.ndarray, faces: np.ndarray | None = None
) -> Triangulation:
    """Triangles of the polygons `faces` (default: all), in face order."""
    points = np.asarray(points, dtype=np.float64)
    starts = face_starts(counts)
    faces = np.arange(len(counts)) if faces is None else np.asarray(faces, dtype=np.int64)
    parts_c, parts_f = [], []
    for k in np.unique(counts[faces]):
        group = faces[counts[faces] == k]
        base = starts[group][:, None] + np.arange(k)  # (P, k)
        if k == 3:
            local = np.zeros((len(group), 1, 3), np.int64) + np.arange(3)
        elif k == 4:
            local = _quads(points[indices[base]])
        else:
            local = _polygons(points[indices[base]])
        parts_c.append(np.take_along_axis(base[:, None, :].repeat(local.shape[1], 1), local, 2).reshape(-1, 3))
        parts_f.append(np.repeat(group, local.shape[1]))
    if not parts_c:
        return Triangulation(np.zeros((0, 3), np.int64), np.zeros(0, np.int64))
    corners, tri_faces = np.concatenate(parts_c), np.concatenate(parts_f)
    if len(parts_c) == 1 and np.all(np.diff(faces) >= 0):
        return Triangulation(corners, tri_faces)
    order = np.argsort(tri_faces, kind="stable")  # face order, as authored
    return Triangulation(corners[order], tri_faces[order])


def _polygons(ring: np.ndarray) -> np.ndarray:
    """(P, k, 3), k >= 5 -> (P, k-2, 3): convex polygons fan (exact for them, O(k)), the
    others are ear-clipped in chunks that bound the (P, k) tests' memory."""
    P, k = ring.shape[:2]
    xy = _project(ring)
    turn = _cross(xy - np.roll(xy, 1, axis=1), np.roll(xy, -1, axis=1) - xy)
    scale = np.abs(xy).max(axis=(1, 2)) + 1e-300
    convex = np.all(turn > -1e-12 * scale[:, None] ** 2, axis=1)
    out = np.empty((P, k - 2, 3), np.int64)
    j = np.arange(1, k - 1)
    out[convex] = np.stack([np.zeros_like(j), j, j + 1], 1)
    concave = np.nonzero(~convex)[0]
    chunk = max(1, _EAR_CELLS // k)
    for lo in range(0, len(concave), chunk):
        rows = concave[lo : lo + chunk]
        out[rows] = _ear_clip(ring[rows])
    return out


def _quads(ring: np.ndarray) -> np.ndarray:
    """(P, 4, 3) -> (P, 2, 3) local corners: split along the diagonal through a reflex vertex
    (a concave quad has at most one), else 0-2."""
    r0, r1, r2, r3 = (ring[:, i] for i in range(4))
    normal = _cross3(r2 - r0, r3 - r1)  # a quad's Newell normal: its diagonals' cross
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

    Each polygon walks a cursor round its remaining vertices, all polygons in step: the
    cursor's vertex is clipped if it is an ear (convex, no other remaining vertex in its
    triangle), then the cursor steps back to re-test the neighbour; otherwise it moves on.
    One test is O(k), so a polygon costs O(k^2) rather than O(k^3). A polygon whose cursor
    goes once round without an ear (self-intersecting, degenerate) clips where it stands, as a
    fan would: still k-2 triangles covering the ring.
    """
    P, k = ring.shape[:2]
    xy = _project(ring)
    scale = np.abs(xy).max(axis=(1, 2)) + 1e-300
    eps = 1e-12 * scale**2
    nxt = np.tile(np.roll(np.arange(k), -1), (P, 1))
    prv = np.tile(np.roll(np.arange(k), 1), (P, 1))
    alive = np.ones((P, k), bool)
    remaining = np.full(P, k)
    cursor = np.zeros(P, np.int64)
    misses = np.zeros(P, np.int64)
    emitted = np.zeros(P, np.int64)
    out = np.empty((P, k - 2, 3), np.int64)
    j = np.arange(k)
    while True:
        rows = np.nonzero(remaining > 3)[0]
        if not len(rows):
            break
        b = cursor[rows]
        a, c = prv[rows, b], nxt[rows, b]
        pa, pb, pc = xy[rows, a], xy[rows, b], xy[rows, c]
        e = eps[rows]
        convex = _cross(pb - pa, pc - pb) > e
        q = xy[rows]  # (R, k, 2)
        d1 = _cross((pb - pa)[:, None], q - pa[:, None])
        d2 = _cross((pc - pb)[:, None], q - pb[:, None])
        d3 = _cross((pa - pc)[:, None], q - pc[:, None])
        inside = (d1 >= -e[:, None]) & (d2 >= -e[:, None]) & (d3 >= -e[:, None])
        other = alive[rows] & (j != a[:, None]) & (j != b[:, None]) & (j != c[:, None])
        clip = (convex & ~np.any(inside & other, axis=1)) | (misses[rows] >= remaining[rows])
        r, ca, cb, cc = rows[clip], a[clip], b[clip], c[clip]
        out[r, emitted[r]] = np.stack([ca, cb, cc], 1)
        emitted[r] += 1
        alive[r, cb] = False
        nxt[r, ca], prv[r, cc] = cc, ca
        remaining[r] -= 1
        cursor[r], misses[r] = ca, 0
        skip = rows[~clip]
        cursor[skip] = c[~clip]
        misses[skip] += 1
    first = np.argmax(alive, axis=1)
    rows = np.arange(P)
    out[rows, emitted] = np.stack([prv[rows, first], first, nxt[rows, first]], 1)
    return out


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def _cross3(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.stack(
        [
            u[:, 1] * v[:, 2] - u[:, 2] * v[:, 1],
            u[:, 2] * v[:, 0] - u[:, 0] * v[:, 2],
            u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0],
        ],
        1,
    )
