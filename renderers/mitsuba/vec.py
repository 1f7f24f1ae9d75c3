"""Float32 vector helpers written out operation by operation as renderers/native_common/vecmath.h
(no fused multiply-add, division as multiplication by the reciprocal where vecmath.h does it),
so that the Dr.Jit passes round like the C++ backend and make the same discrete decisions."""

from __future__ import annotations

import numpy as np

from .env import load

mi, dr, _variant, _ = load()

PI = float(np.float32(np.pi))  # kPi
INV_PI = float(np.float32(1.0) / np.float32(np.pi))  # 1.0f / kPi
TWO_PI = float(np.float32(2.0) * np.float32(np.pi))  # 2 * kPi
HALF_PI = float(np.float32(np.pi) / np.float32(2.0))
QUARTER_PI = float(np.float32(np.pi) / np.float32(4.0))
LUMA = (float(np.float32(0.2126)), float(np.float32(0.7152)), float(np.float32(0.0722)))


def V3(x, y, z):
    return mi.Vector3f(x, y, z)


def dot(a, b):
    return a.x * b.x + a.y * b.y + a.z * b.z


def cross(a, b):
    return V3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x)


def scale(a, s):
    return V3(a.x * s, a.y * s, a.z * s)


def div(a, s):
    return scale(a, 1.0 / s)


def length(a):
    return dr.sqrt(dot(a, a))


def normalize(a):
    l = length(a)
    inv = 1.0 / l
    return dr.select(l > 0, V3(a.x * inv, a.y * inv, a.z * inv), V3(0, 0, 0))


def max_abs(a):
    return dr.maximum(dr.abs(a.x), dr.maximum(dr.abs(a.y), dr.abs(a.z)))


def luminance(c):
    return LUMA[0] * c.x + LUMA[1] * c.y + LUMA[2] * c.z


def select3(m, a, b):
    return V3(dr.select(m, a.x, b.x), dr.select(m, a.y, b.y), dr.select(m, a.z, b.z))


def affine_point(m, p):
    """Mat4::point: a float64 4x4 (numpy) times a float32 point, accumulated in double, cast to float."""
    x, y, z = mi.Float64(p.x), mi.Float64(p.y), mi.Float64(p.z)
    o = opaque_matrix(m)
    out = []
    for r in range(3):
        v = x * o[r][0] + y * o[r][1] + z * o[r][2] + o[r][3]
        out.append(mi.Float(v))
    return V3(*out)


def opaque_matrix(m):
    """The 3x4 of a float64 matrix as opaque JIT scalars (kernel parameters, not literals: a
    moving camera then reuses its compiled kernels)."""
    return [[dr.opaque(mi.Float64, float(m[r, c])) for c in range(4)] for r in range(3)]


def affine_point_gathered(rows, p):
    """As affine_point with a per-lane matrix: rows[r][c] are Float64 arrays (gathered by mesh)."""
    x, y, z = mi.Float64(p.x), mi.Float64(p.y), mi.Float64(p.z)
    return V3(*[mi.Float(x * rows[r][0] + y * rows[r][1] + z * rows[r][2] + rows[r][3]) for r in range(3)])


def inverse_affine(a: np.ndarray) -> np.ndarray:
    """vecmath.h inverseAffine (cofactors in double)."""
    m = a
    det = (
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    )
    r = np.eye(4)
    i = 1.0 / det if det != 0 else 0.0
    r[0][0] = (m[1][1] * m[2][2] - m[1][2] * m[2][1]) * i
    r[0][1] = (m[0][2] * m[2][1] - m[0][1] * m[2][2]) * i
    r[0][2] = (m[0][1] * m[1][2] - m[0][2] * m[1][1]) * i
    r[1][0] = (m[1][2] * m[2][0] - m[1][0] * m[2][2]) * i
    r[1][1] = (m[0][0] * m[2][2] - m[0][2] * m[2][0]) * i
    r[1][2] = (m[0][2] * m[1][0] - m[0][0] * m[1][2]) * i
    r[2][0] = (m[1][0] * m[2][1] - m[1][1] * m[2][0]) * i
    r[2][1] = (m[0][1] * m[2][0] - m[0][0] * m[2][1]) * i
    r[2][2] = (m[0][0] * m[1][1] - m[0][1] * m[1][0]) * i
    for k in range(3):
        r[k][3] = -(r[k][0] * m[0][3] + r[k][1] * m[1][3] + r[k][2] * m[2][3])
    return r
