"""Pick weights of textured emitters: each triangle's mean texel over its uv footprint.

The weight only steers sampling (every backend evaluates the texture's bilinear radiance at the
sampled point), but a zero weight means "never sampled", so it must be zero only where the
triangle emits nothing. The footprint used is therefore conservative: the texels the bilinear
filter can reach from the triangle's uv bounding box (wrapped per axis; a box that wraps around
a repeat or mirror seam takes the whole axis). Its mean (a summed-area table, vectorised over
triangles) is the weight; its count of non-black texels (an integer table, exact) decides zero.
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np

from .ir import Texture


def _axis_ranges(lo: np.ndarray, hi: np.ndarray, n: int, mode: str) -> tuple[np.ndarray, np.ndarray]:
    """Inclusive texel index ranges [first, last] on an axis of n texels (last < first: none)
    covering every texel bilinear lookups at coordinates in [lo, hi] (in [0, 1] units) touch."""
    first = np.floor(lo * n - 0.5).astype(np.int64)
    last = np.floor(hi * n - 0.5).astype(np.int64) + 1
    if mode == "clamp":
        return np.clip(first, 0, n - 1), np.clip(last, 0, n - 1)
    if mode == "black":
        return np.maximum(first, 0), np.minimum(last, n - 1)
    length = last - first + 1
    start = first % n if mode == "repeat" else first % (2 * n)
    end = start + length - 1
    whole = length >= n
    if mode == "repeat":
        whole |= end >= n
        a, b = start, end
    else:  # mirror, period 2n: the range lies in one copy (reflected in the second) or takes all
        whole |= (start < n) & (end >= n) | (end >= 2 * n)
        reflected = start >= n
        a = np.where(reflected, 2 * n - 1 - end, start)
        b = np.where(reflected, 2 * n - 1 - start, end)
    return np.where(whole, 0, a), np.where(whole, n - 1, b)


def _box_sums(table: np.ndarray, r0, r1, c0, c1) -> np.ndarray:
    """Sums of rows r0..r1, columns c0..c1 (inclusive) from a (H+1, W+1, ...) summed-area table."""
    return table[r1 + 1, c1 + 1] - table[r0, c1 + 1] - table[r1 + 1, c0] + table[r0, c0]


_CACHE: OrderedDict[tuple[int, int], tuple[Texture, np.ndarray, np.ndarray]] = OrderedDict()
_CACHE_SIZE = 16


def cached_footprint_means(texture: Texture, uvs: np.ndarray) -> np.ndarray:
    """footprint_means, remembered for the same texture and uv arrays (the emitter records of
    every frame of a scene ask again; the weights do not change with the frame)."""
    key = (id(texture), id(uvs))
    hit = _CACHE.get(key)
    if hit is not None and hit[0] is texture and hit[1] is uvs:
        _CACHE.move_to_end(key)
        return hit[2]
    means = footprint_means(texture, uvs)
    _CACHE[key] = (texture, uvs, means)
    while len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return means


def footprint_means(texture: Texture, uvs: np.ndarray) -> np.ndarray:
    """(T, 3) mean linear RGB over each triangle's conservative footprint; exactly 0 where every
    texel the triangle can see is black (and only there). uvs: (T, 3, 2)."""
    pixels = np.asarray(texture.pixels, np.float64)[::-1]  # row j counted from the bottom (v up)
    h, w = pixels.shape[:2]
    uv = np.asarray(uvs, np.float64)
    c0, c1 = _axis_ranges(uv[:, :, 0].min(1), uv[:, :, 0].max(1), w, texture.wrap_s)
    r0, r1 = _axis_ranges(uv[:, :, 1].min(1), uv[:, :, 1].max(1), h, texture.wrap_t)
    empty = (c1 < c0) | (r1 < r0)  # black wrap: the whole footprint lies outside the image
    c0, c1, r0, r1 = (np.where(empty, 0, x) for x in (c0, c1, r0, r1))
    sums = np.zeros((h + 1, w + 1, 3))
    sums[1:, 1:] = pixels.cumsum(0).cumsum(1)
    lit = np.zeros((h + 1, w + 1), np.int64)
    lit[1:, 1:] = (pixels.max(2) > 0).astype(np.int64).cumsum(0).cumsum(1)
    count = (r1 - r0 + 1) * (c1 - c0 + 1)
    mean = np.maximum(_box_sums(sums, r0, r1, c0, c1), 0.0) / count[:, None]
    nonblack = (_box_sums(lit, r0, r1, c0, c1) > 0) & ~empty
    # a footprint with a lit texel keeps a positive weight whatever the table's rounding
    floor = 1e-6 * pixels.reshape(-1, 3).max(0)
    return np.where(nonblack[:, None], np.maximum(mean, floor), 0.0)


def textured_radiance(record: np.ndarray, textures: list[Texture], u: float, v: float) -> np.ndarray:
    """The readable definition of a textured triangle record's radiance at the point sampled
    from (u, v) (docs/interchange.md: barycentrics (1 - su, su (1 - v), su v), su = sqrt(u)):
    the record's radiance x the bilinear lookup at the uv interpolated the same way (the albedo's
    readable lookup; imported here so that the weights above need nothing outside the IR)."""
    from .albedo import texture_lookup

    radiance = np.asarray(record[13:16], np.float64)
    if record[31] == 0:
        return radiance
    su = np.sqrt(u)
    b = np.array([1 - su, su * (1 - v), su * v])
    uv = b @ np.asarray(record[20:26], np.float64).reshape(3, 2)
    t = textures[int(record[30])]
    return radiance * texture_lookup(t.pixels, t.wrap_s, t.wrap_t, float(uv[0]), float(uv[1]))
