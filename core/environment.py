"""Dome lights' lat-long maps as one table of texels, with the sampling distribution built once
here (docs/interchange.md "Environment texels"); backends only look it up.

Per dome of W x H texels (row r, column c, index r * W + c), in the dome's local frame:
  longitude lon = pi (1 - 2 x), x in [0, 1) across the image; polar angle theta = pi y from the
  +Y pole, y in [0, 1) down the image; direction (sin theta sin lon, cos theta, sin theta cos lon).
  A texel spans dOmega = (2 pi / W) (cos(pi r / H) - cos(pi (r + 1) / H)).
Texel i is picked with probability w_i / sum w, w_i = luminance(L * texel_i) * dOmega_i, through
Vose's alias table (O(1)); the direction is then uniform in (longitude, cos theta) over the texel,
so the pdf is constant on it: pdf_i = (w_i / sum w) / dOmega_i per steradian. Radiance is the
texel's (nearest lookup): piecewise constant like the pdf, so a black texel is never sampled and
a lone bright one ("a sun") is found exactly.
Row layout (8 float32): R, G, B, pdf (1/sr), alias probability, alias index (within the dome),
0, 0.
"""

from __future__ import annotations

import numpy as np

from .ir import Light, Scene
from .rec709 import luminance

TEXEL_FLOATS = 8


def texel_solid_angles(width: int, height: int) -> np.ndarray:
    """(H, W) solid angle of each texel."""
    cos_edges = np.cos(np.pi * np.arange(height + 1) / height)
    band = (2 * np.pi / width) * (cos_edges[:-1] - cos_edges[1:])
    return np.repeat(band[:, None], width, axis=1)


def _weights(light: Light) -> np.ndarray:
    tex = light.texture
    if tex is None:
        raise ValueError(f"{light.path}: an untextured dome has no texel weights")
    lum = luminance(tex * np.asarray(light.radiance, dtype=np.float64))
    return lum * texel_solid_angles(tex.shape[1], tex.shape[0])


def dome_power_weight(light: Light) -> float:
    """Irradiance a plane would get from the whole dome averaged over orientations,
    (1/4) integral of luminance(L) over the sphere: pi L for a constant dome (the alias weight is
    this times pi R^2 of the scene's bounding sphere, as for a distant light)."""
    if light.texture is None:
        return float(luminance(np.asarray(light.radiance, dtype=np.float64))) * np.pi
    return float(_weights(light).sum()) / 4.0


def dome_offsets(scene: Scene) -> dict[int, int]:
    """Light index -> first row of its texels in the table (textured domes, in light order)."""
    out, at = {}, 0
    for i, light in enumerate(scene.lights):
        if light.type == "dome" and light.texture is not None:
            out[i] = at
            at += light.texture.shape[0] * light.texture.shape[1]
    return out


def alias_table(weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vose's alias method: (probability, alias) with P(i) = weights_i / sum (weights >= 0)."""
    n = len(weights)
    total = float(np.sum(weights))
    prob = np.ones(n, dtype=np.float64)
    alias = np.arange(n, dtype=np.int64)
    if n == 0 or total <= 0:
        return prob, alias
    scaled = np.asarray(weights, dtype=np.float64) * (n / total)
    small = list(np.nonzero(scaled < 1.0)[0][::-1])
    large = list(np.nonzero(scaled >= 1.0)[0][::-1])
    while small and large:
        s, l = small.pop(), large[-1]
        prob[s], alias[s] = scaled[s], l
        scaled[l] = (scaled[l] + scaled[s]) - 1.0
        if scaled[l] < 1.0:
            large.pop()
            small.append(l)
    return prob, alias  # leftovers keep probability 1 (float round-off)


_ROWS: dict = {}  # (id of the texture, radiance) -> (texture, rows): a big map's table is built once


def environment_table(scene: Scene) -> np.ndarray:
    """(T, TEXEL_FLOATS) float32 rows of every textured dome (dome_offsets gives each one's start)."""
    rows = [_dome_rows(light) for light in scene.lights if light.type == "dome" and light.texture is not None]
    if not rows:
        return np.zeros((0, TEXEL_FLOATS), dtype=np.float32)
    return np.concatenate(rows)


def _dome_rows(light: Light) -> np.ndarray:
    key = (id(light.texture), tuple(float(x) for x in light.radiance))
    hit = _ROWS.get(key)
    if hit is not None and hit[0] is light.texture:
        return hit[1]
    if len(_ROWS) > 8:
        _ROWS.clear()
    tex = light.texture
    assert tex is not None  # _dome_rows is only called for textured domes
    w = _weights(light)
    total = w.sum()
    flat = w.reshape(-1)
    pdf = np.where(total > 0, flat / max(total, 1e-300), 0.0) / texel_solid_angles(tex.shape[1], tex.shape[0]).reshape(
        -1
    )
    prob, alias = alias_table(flat)
    r = np.zeros((flat.size, TEXEL_FLOATS), dtype=np.float64)
    r[:, 0:3] = tex.reshape(-1, 3)
    r[:, 3], r[:, 4], r[:, 5] = pdf, prob, alias
    out = r.astype(np.float32)
    out.flags.writeable = False
    _ROWS[key] = (tex, out)  # holding the texture keeps its id from being reused
    return out


def latlong_direction(x: np.ndarray, cos_theta: np.ndarray) -> np.ndarray:
    """Dome-local unit directions at image coordinate x in [0, 1) and cos(polar angle)."""
    lon = np.pi * (1.0 - 2.0 * x)
    sin_t = np.sqrt(np.maximum(0.0, 1.0 - cos_theta**2))
    return np.stack([sin_t * np.sin(lon), cos_theta, sin_t * np.cos(lon)], axis=-1)


def latlong_texel(d: np.ndarray, width: int, height: int) -> np.ndarray:
    """Texel index (row * W + column) of dome-local unit directions (N, 3)."""
    x = 0.5 - np.arctan2(d[..., 0], d[..., 2]) / (2 * np.pi)
    col = np.minimum((x * width).astype(np.int64), width - 1) % width
    theta = np.arccos(np.clip(d[..., 1], -1.0, 1.0))
    row = np.minimum((theta / np.pi * height).astype(np.int64), height - 1)
    return row * width + col


def dome_direction(record: np.ndarray, texels: np.ndarray, u: float, v: float):
    """(world direction, radiance, pdf per sr) of a dome record's sample (u, v): the readable
    definition the backends' domeDirection follow (tests/vectors/emitters.json)."""
    off, width, height = (int(x) for x in record[1:4])
    a, b, n, L = record[4:7], record[7:10], record[10:13], record[13:16]
    if width == 0:
        z = 1.0 - 2.0 * u
        r = np.sqrt(max(0.0, 1.0 - z * z))
        local = np.array([r * np.cos(2 * np.pi * v), r * np.sin(2 * np.pi * v), z])
        radiance, pdf = np.asarray(L, dtype=np.float64), 1.0 / (4 * np.pi)
    else:
        count = width * height
        i = min(int(u * count), count - 1)
        frac = u * count - i
        prob = texels[off + i, 4]
        texel, s = (i, frac / prob) if frac < prob else (int(texels[off + i, 5]), (frac - prob) / (1 - prob))
        s = min(s, 0.99999994)
        row, col = divmod(texel, width)
        c0, c1 = np.cos(np.pi * row / height), np.cos(np.pi * (row + 1) / height)
        local = latlong_direction(np.array((col + s) / width), np.array(c0 + v * (c1 - c0)))
        radiance = L * texels[off + texel, 0:3]
        pdf = float(texels[off + texel, 3])
    d = a * local[0] + b * local[1] + n * local[2]
    return d / np.linalg.norm(d), radiance, pdf


def dome_radiance(record: np.ndarray, texels: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Radiance of a dome record seen along world direction d (nearest texel)."""
    off, width, height = (int(x) for x in record[1:4])
    L = np.asarray(record[13:16], dtype=np.float64)
    if width == 0:
        return L
    local = np.array([d @ record[4:7], d @ record[7:10], d @ record[10:13]])
    return L * texels[off + int(latlong_texel(local, width, height)), 0:3]
