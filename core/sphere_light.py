"""Sampling a sphere light by the cone it subtends at the shading point (docs/spec.md, "Sphere
lights"): the readable definition the shared vectors (tests/vectors/emitters.json) are written
from and every backend's emitters reproduce.

A sphere record (core/emitters.py) has its centre at `p` and its radius in `param`. A light
sample keeps the point's sphere coordinates (u, v): z = 1 - 2u, phi = 2 pi v around the centre
(pointOn's map), so the reuse passes move the sample by the identity shift as for any area light.
Seen from x outside the sphere, the point is drawn uniformly in the solid angle of the cone
(pbrt-v4's Sphere::Sample: the angle theta from the cone's axis, then the point's angle alpha at
the centre), and its pdf in the area measure is cos(theta_y) / (d^2 Omega): zero on the far side.
From x inside or on the sphere the whole area is sampled (pdf 1 / area), as a sphere of radius 0
(its record emits nothing and is never picked) has pdf 0.
"""

from __future__ import annotations

import numpy as np


def orthonormal_basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Duff et al.'s frame around unit n: the one emitters.cpp's orthonormalBasis builds."""
    sign = 1.0 if n[2] >= 0 else -1.0
    a = -1.0 / (sign + n[2])
    c = n[0] * n[1] * a
    t = np.array([1.0 + sign * n[0] * n[0] * a, sign * c, -sign * n[0]])
    b = np.array([c, sign + n[1] * n[1] * a, -n[1]])
    return t, b


def sphere_cone(centre, radius: float, x) -> tuple[np.ndarray, float, float] | None:
    """(unit axis from the centre towards x, sin^2 and 1 - cos of the cone's half-angle), or
    None where x is inside or on the sphere or the radius is 0 (the whole area is sampled)."""
    w = np.asarray(x, float) - np.asarray(centre, float)
    dc2 = float(w @ w)
    r2 = float(radius) ** 2
    if not radius > 0 or not dc2 > r2:
        return None
    sin2 = r2 / dc2
    # 1 - sqrt(1 - s) without the cancellation of a small cone
    return w / np.sqrt(dc2), sin2, sin2 / (1.0 + np.sqrt(1.0 - sin2))


def sphere_point(centre, radius: float, u: float, v: float) -> np.ndarray:
    """The point with sphere coordinates (u, v): emitters.cpp pointOn's map."""
    z = 1.0 - 2.0 * u
    r = np.sqrt(max(0.0, 1.0 - z * z))
    phi = 2.0 * np.pi * v
    return np.asarray(centre, float) + np.array([r * np.cos(phi), r * np.sin(phi), z]) * radius


def sphere_uv(n: np.ndarray) -> tuple[float, float]:
    """The sphere coordinates (u, v) in [0, 1] x [0, 1) of the unit outward normal n."""
    u = min(1.0, max(0.0, 0.5 * (1.0 - float(n[2]))))
    v = float(np.arctan2(n[1], n[0])) / (2.0 * np.pi)
    v = v + 1.0 if v < 0 else v
    return u, 0.0 if v >= 1.0 else v


def sample_visible_sphere(centre, radius: float, x, u1: float, u2: float) -> tuple[float, float]:
    """The sphere coordinates (u, v) of the point that (u1, u2) draw uniformly in the cone the
    sphere subtends at x; (u1, u2) themselves where the whole area is sampled."""
    cone = sphere_cone(centre, radius, x)
    if cone is None:
        return u1, u2
    axis, sin2_max, one_minus_cos_max = cone
    t = u1 * one_minus_cos_max  # 1 - cos(theta), theta from the axis of the cone at x
    sin2_theta, cos_theta = t * (2.0 - t), 1.0 - t
    # alpha: the point's angle at the centre from the axis (pbrt-v4 Sphere::Sample)
    cos_alpha = sin2_theta / np.sqrt(sin2_max) + cos_theta * np.sqrt(max(0.0, 1.0 - sin2_theta / sin2_max))
    sin_alpha = np.sqrt(max(0.0, 1.0 - cos_alpha * cos_alpha))
    phi = 2.0 * np.pi * u2
    tangent, bitangent = orthonormal_basis(axis)
    n = axis * cos_alpha + (tangent * np.cos(phi) + bitangent * np.sin(phi)) * sin_alpha
    return sphere_uv(n)


def sphere_area_pdf(centre, radius: float, x, u: float, v: float) -> float:
    """The pdf, in the area measure of the sphere, of the point (u, v) as drawn from x (the
    emitter's pick probability not included)."""
    return sphere_point_pdf(centre, radius, x, sphere_point(centre, radius, u, v))


def sphere_point_pdf(centre, radius: float, x, q) -> float:
    """sphere_area_pdf of the point q on the sphere."""
    if not radius > 0:
        return 0.0
    cone = sphere_cone(centre, radius, x)
    if cone is None:
        return 1.0 / (4.0 * np.pi * radius * radius)
    q = np.asarray(q, float)
    w = q - np.asarray(x, float)
    d2 = float(w @ w)
    if not d2 > 0:
        return 0.0
    ny = q - np.asarray(centre, float)
    ny /= np.linalg.norm(ny)
    cos_y = max(0.0, float(-(ny @ w)) / np.sqrt(d2))
    return cos_y / (d2 * 2.0 * np.pi * cone[2])
