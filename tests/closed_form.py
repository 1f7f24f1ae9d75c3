"""Closed forms for render tests (pbrt-v4's analytic-scene idea)."""
from __future__ import annotations

import numpy as np


def polygon_irradiance(x: np.ndarray, n: np.ndarray, vertices: np.ndarray, radiance: float) -> np.ndarray:
    """Irradiance at points x (P, 3) with normal n from a uniform Lambertian polygon (Lambert 1760):
    E = L / 2 * |sum_i theta_i (n . gamma_i)|, theta_i the angle subtended by edge i and gamma_i
    the unit normal of the plane through x and that edge. Valid when the polygon is wholly above
    the surface's tangent plane (the test scenes are placed so)."""
    total = np.zeros(len(x))
    k = len(vertices)
    for i in range(k):
        a = vertices[i] - x
        b = vertices[(i + 1) % k] - x
        a /= np.linalg.norm(a, axis=1, keepdims=True)
        b /= np.linalg.norm(b, axis=1, keepdims=True)
        theta = np.arccos(np.clip((a * b).sum(axis=1), -1, 1))
        g = np.cross(a, b)
        g /= np.linalg.norm(g, axis=1, keepdims=True)
        total += theta * (g @ n)
    return radiance / 2 * np.abs(total)
