"""The primary ray of a pixel: the one definition every backend must match.

Pixel (px, py) has its centre at (px + 0.5, py + 0.5); row 0 is the TOP of the image, +X right.
The frame's lens (Camera.lens_at) gives tan_half_fov_y and the projection's shift (aperture
offsets, in units of the half image): x = (2 (px + 0.5) / W - 1 + shift_x) t aspect,
y = (1 - 2 (py + 0.5) / H + shift_y) t.
"""

from __future__ import annotations

import numpy as np

from core.ir import Scene


def primary_ray(scene: Scene, frame: int, px: float, py: float) -> tuple[np.ndarray, np.ndarray]:
    """(origin, unit direction) in world space."""
    w, h = scene.resolution
    t, sx, sy = scene.camera.lens_at(frame)
    x = (2.0 * (px + 0.5) / w - 1.0 + sx) * t * scene.aspect
    y = (1.0 - 2.0 * (py + 0.5) / h + sy) * t
    m = scene.camera.to_world[frame]
    direction = m[:3, :3] @ np.array([x, y, -1.0])
    return m[:3, 3].copy(), direction / np.linalg.norm(direction)
