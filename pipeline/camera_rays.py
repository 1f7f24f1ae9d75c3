"""The primary ray of a pixel: the one definition every backend must match.

Pixel (px, py) has its centre at (px + 0.5, py + 0.5); row 0 is the TOP of the image, +X right.
The frame's lens (Camera.lens_at) gives tan_half_fov_y and the projection's shift (aperture
offsets, in units of the half image): x = (2 (px + 0.5) / W - 1 + shift_x) t aspect,
y = (1 - 2 (py + 0.5) / H + shift_y) t.
"""

from __future__ import annotations

import numpy as np

from core.ir import Scene


def primary_rays(scene: Scene, frame: int, px: np.ndarray, py: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(origins (N, 3), unit directions (N, 3)) in world space of pixel positions (px, py) (N,).

    Perspective: every ray leaves the camera's position along R (x, y, -1). Orthographic: the rays
    are parallel, along R (0, 0, -1), leaving the points M (x, y, 0) of the view window, with the
    same x, y (then in camera units: the window's half height times the normalised position)."""
    w, h = scene.resolution
    t, sx, sy = scene.camera.lens_at(frame)
    x = (2.0 * (np.asarray(px, np.float64) + 0.5) / w - 1.0 + sx) * t * scene.aspect
    y = (1.0 - 2.0 * (np.asarray(py, np.float64) + 0.5) / h + sy) * t
    m = scene.camera.to_world[frame]
    if scene.camera.orthographic:
        d = np.broadcast_to(m[:3, :3] @ np.array([0.0, 0.0, -1.0]), (len(x), 3))
        o = np.stack([x, y, np.zeros_like(x)], 1) @ m[:3, :3].T + m[:3, 3]
    else:
        d = np.stack([x, y, -np.ones_like(x)], 1) @ m[:3, :3].T
        o = np.broadcast_to(m[:3, 3], (len(x), 3))
    return np.array(o), d / np.linalg.norm(d, axis=1, keepdims=True)


def primary_ray(scene: Scene, frame: int, px: float, py: float) -> tuple[np.ndarray, np.ndarray]:
    """(origin, unit direction) in world space."""
    o, d = primary_rays(scene, frame, np.array([px]), np.array([py]))
    return o[0], d[0]
