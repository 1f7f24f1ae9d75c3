"""The shading albedo of a surface point in plain scalar Python: the readable statement of what
every backend computes at a primary hit (renderers/native_common/albedo.cpp for Embree,
shaders/albedo.glsl for Vulkan, renderers/mitsuba/albedo.py for Mitsuba's passes). It generates
the shared test vectors (tests/vectors/albedo.json) that each backend's vector check runs.

albedo = (corner albedo interpolated with the hit's barycentrics, or the mesh's constant albedo)
         x (bilinear texture lookup at the uv interpolated the same way, when the mesh has one).

Texture convention (core/ir.py's Texture): row 0 is the image's top row; uv (0, 0) is the
bottom-left corner; texel (i, j), j counted from the bottom, has its centre at
((i + 0.5) / W, (j + 0.5) / H). Bilinear filtering blends the 4 nearest texel centres, each
index wrapped per axis: repeat (modulo), clamp (to the edge texel), mirror (period 2N, the edge
texel repeated at each reflection, as CUDA's and Dr.Jit's mirror), black (a texel index outside
[0, N) contributes 0). Float32 rounding is not modelled; the vectors' tolerances allow for it.
"""

from __future__ import annotations

import math

import numpy as np

WRAP_MODES = ("repeat", "clamp", "mirror", "black")  # core/ir.py's, in this order in every backend


def wrap_index(i: int, n: int, mode: str) -> int | None:
    """Texel index i on an axis of n texels under a wrap mode; None: the texel is black."""
    if mode == "repeat":
        return i % n
    if mode == "clamp":
        return min(max(i, 0), n - 1)
    if mode == "mirror":
        m = i % (2 * n)
        return m if m < n else 2 * n - 1 - m
    if mode == "black":
        return i if 0 <= i < n else None
    raise ValueError(f"unknown wrap mode {mode!r} (one of {', '.join(WRAP_MODES)})")


def texture_lookup(pixels: np.ndarray, wrap_s: str, wrap_t: str, u: float, v: float) -> np.ndarray:
    """Bilinear RGB of an (H, W, 3) image (row 0 on top) at uv (u, v), (0, 0) bottom-left."""
    h, w = pixels.shape[:2]
    x, y = u * w - 0.5, v * h - 0.5  # y: continuous texel row counted from the bottom
    i0, j0 = math.floor(x), math.floor(y)
    fx, fy = x - i0, y - j0
    out = np.zeros(3)
    for dj, wy in ((0, 1.0 - fy), (1, fy)):
        j = wrap_index(j0 + dj, h, wrap_t)
        for di, wx in ((0, 1.0 - fx), (1, fx)):
            i = wrap_index(i0 + di, w, wrap_s)
            if i is not None and j is not None:
                out += wx * wy * pixels[h - 1 - j, i].astype(np.float64)
    return out


def surface_albedo(albedo, corner_albedo, uvs, texture, barycentrics) -> np.ndarray:
    """albedo (3,) constant; corner_albedo (3, 3) or None; uvs (3, 2) or None; texture
    (pixels, wrap_s, wrap_t) or None (needs uvs); barycentrics (b0, b1, b2) of the hit."""
    b = np.asarray(barycentrics, np.float64)
    base = b @ np.asarray(corner_albedo, np.float64) if corner_albedo is not None else np.asarray(albedo, np.float64)
    if texture is None:
        return base
    u, v = b @ np.asarray(uvs, np.float64)
    pixels, wrap_s, wrap_t = texture
    return base * texture_lookup(pixels, wrap_s, wrap_t, float(u), float(v))
