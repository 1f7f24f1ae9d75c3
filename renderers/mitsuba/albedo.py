"""The shading albedo at the passes' primary hits in Dr.Jit (core/albedo.py is the readable
definition; tests/vectors/albedo.json is shared with the C++ and GLSL lookups): corner albedo
interpolated with the hit's barycentrics (or the mesh's constant albedo) times the bilinear
texture lookup at the interpolated uv, every wrap mode exact. The reference does not use this:
Mitsuba's own integrator reads the albedo through its own textures (scene.py).

    python -m renderers.mitsuba.albedo FILE.json   # prints the JSON of visreuse-embree-vectors
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass

import numpy as np

from core.ir import Scene

from .env import load
from .vec import V3, dot

mi, dr, _variant, _ = load()

WRAP = {"repeat": 0, "clamp": 1, "mirror": 2, "black": 3}  # core/ir.py WRAP_MODES order
FAR = 1048576.0  # 2^20: beyond it x is brought near the image first (native_common/albedo.cpp)


def _ints(values) -> object:
    return mi.Int32(np.concatenate([np.asarray(values, np.int32).ravel(), [0]]))  # padded: never a literal


def _floats(arrays: list) -> tuple[object, list[int]]:
    """One flat Float array of the given arrays (None skipped) and each one's offset (-1: None)."""
    offsets, chunks, n = [], [], 0
    for a in arrays:
        if a is None:
            offsets.append(-1)
            continue
        flat = np.asarray(a, np.float32).ravel()
        offsets.append(n)
        chunks.append(flat)
        n += len(flat)
    chunks.append(np.zeros(1, np.float32))
    return mi.Float(np.concatenate(chunks)), offsets


@dataclass
class AlbedoTables:
    """Per mesh: corner-albedo and uv offsets and texture index (-1: none); per texture: texel
    offset, width, height, wrap modes; the flat arrays they point into."""

    corner_off: object
    uv_off: object
    texture: object
    corners: object
    uvs: object
    tex_off: object
    tex_w: object
    tex_h: object
    wrap_s: object
    wrap_t: object
    texels: object

    @staticmethod
    def build(meshes: list[tuple], textures: list[tuple]) -> AlbedoTables:
        """meshes: (corner_albedo | None, uvs | None, texture index | None) each; textures:
        (pixels (H, W, 3), wrap_s, wrap_t) each."""
        corners, corner_off = _floats([m[0] for m in meshes])
        uvs, uv_off = _floats([m[1] if m[2] is not None else None for m in meshes])
        texels, tex_off = _floats([t[0] for t in textures])
        return AlbedoTables(
            _ints(corner_off),
            _ints(uv_off),
            _ints([-1 if m[2] is None else m[2] for m in meshes]),
            corners,
            uvs,
            _ints(tex_off),
            _ints([np.shape(t[0])[1] for t in textures]),
            _ints([np.shape(t[0])[0] for t in textures]),
            _ints([WRAP[t[1]] for t in textures]),
            _ints([WRAP[t[2]] for t in textures]),
            texels,
        )

    @staticmethod
    def of_scene(scene: Scene) -> AlbedoTables:
        return AlbedoTables.build(
            [(m.corner_albedo, m.uvs, m.albedo_texture) for m in scene.meshes],
            [(t.pixels, t.wrap_s, t.wrap_t) for t in scene.textures],
        )


def _wrap(i, n, mode):
    """Texel index under the wrap mode; -1: black. A non-negative multiple of both periods (n,
    2n) is added before %, as renderers/vulkan/shaders/albedo.glsl does (indices stay within +-(2^20 + 2))."""
    period = 2 * n
    k = i + period * (mi.Int32(2097152) // period + 1)
    m = k % period
    mirrored = dr.select(m < n, m, period - 1 - m)
    black = dr.select((i >= 0) & (i < n), i, -1)
    return dr.select(
        mode == 0, k % n, dr.select(mode == 1, dr.clip(i, 0, n - 1), dr.select(mode == 2, mirrored, black))
    )


def _floor(x, n, mode):
    far_clamped = dr.select(x < 0, -2.0, mi.Float(n) + 2.0)
    period = mi.Float(2 * n)
    far_periodic = x - period * dr.floor(x / period) + period
    x = dr.select(dr.abs(x) > FAR, dr.select((mode == 1) | (mode == 3), far_clamped, far_periodic), x)
    f = dr.floor(x)
    return mi.Int32(f), x - f


def texture_lookup(t: AlbedoTables, texture, u, v, active):
    """Bilinear RGB of texture `texture` (Int32 per lane) at (u, v), (0, 0) bottom-left."""
    w = dr.gather(mi.Int32, t.tex_w, texture, active)
    h = dr.gather(mi.Int32, t.tex_h, texture, active)
    ws = dr.gather(mi.Int32, t.wrap_s, texture, active)
    wt = dr.gather(mi.Int32, t.wrap_t, texture, active)
    base = dr.gather(mi.Int32, t.tex_off, texture, active)
    w, h = dr.maximum(w, 1), dr.maximum(h, 1)
    i0, fx = _floor(u * mi.Float(w) - 0.5, w, ws)
    j0, fy = _floor(v * mi.Float(h) - 0.5, h, wt)  # rows counted from the bottom
    out = V3(0.0, 0.0, 0.0)
    for dj, wy in ((0, 1.0 - fy), (1, fy)):
        j = _wrap(j0 + dj, h, wt)
        for di, wx in ((0, 1.0 - fx), (1, fx)):
            i = _wrap(i0 + di, w, ws)
            ok = active & (i >= 0) & (j >= 0)
            o = mi.UInt32(dr.maximum(base + 3 * ((h - 1 - j) * w + i), 0))
            weight = wx * wy
            texel = V3(*[dr.gather(mi.Float, t.texels, o + c, ok) for c in range(3)])
            out = V3(out.x + texel.x * weight, out.y + texel.y * weight, out.z + texel.z * weight)
    return out


def surface_albedo(t: AlbedoTables, mesh, prim, b1, b2, constant, active):
    """The albedo of triangle `prim` (UInt32) of mesh `mesh` (UInt32) at barycentrics
    (1 - b1 - b2, b1, b2); `constant` (Vector3f) is the mesh's albedo."""
    b0 = 1.0 - b1 - b2
    corner = dr.gather(mi.Int32, t.corner_off, mesh, active)
    has_corners = active & (corner >= 0)
    c = mi.UInt32(dr.maximum(corner, 0)) + 9 * prim
    g = [dr.gather(mi.Float, t.corners, c + k, has_corners) for k in range(9)]
    base = V3(*[dr.select(has_corners, g[k] * b0 + g[3 + k] * b1 + g[6 + k] * b2, constant[k]) for k in range(3)])
    texture = dr.gather(mi.Int32, t.texture, mesh, active)
    textured = active & (texture >= 0)
    uo = mi.UInt32(dr.maximum(dr.gather(mi.Int32, t.uv_off, mesh, textured), 0)) + 6 * prim
    q = [dr.gather(mi.Float, t.uvs, uo + k, textured) for k in range(6)]
    u = q[0] * b0 + q[2] * b1 + q[4] * b2
    v = q[1] * b0 + q[3] * b1 + q[5] * b2
    tex = texture_lookup(t, mi.UInt32(dr.maximum(texture, 0)), u, v, textured)
    return V3(*[dr.select(textured, base[k] * tex[k], base[k]) for k in range(3)])


def barycentrics(p, v0, v1, v2):
    """(b1, b2) of p on (v0, v1, v2), clamped into the triangle (native_common/albedo.cpp's)."""
    e1, e2, d = v1 - v0, v2 - v0, p - v0
    d11, d12, d22, dp1, dp2 = dot(e1, e1), dot(e1, e2), dot(e2, e2), dot(d, e1), dot(d, e2)
    det = d11 * d22 - d12 * d12
    ok = det != 0
    b1 = dr.maximum(dr.select(ok, (d22 * dp1 - d12 * dp2) / det, 0.0), 0.0)
    b2 = dr.maximum(dr.select(ok, (d11 * dp2 - d12 * dp1) / det, 0.0), 0.0)
    s = b1 + b2
    return dr.select(s > 1, b1 / s, b1), dr.select(s > 1, b2 / s, b2)


def shading_albedo(scene: Scene, mesh, prim, position, v, constant, active):
    """What the G-buffer stores: the albedo at `position` on triangle `prim` of mesh `mesh`
    with world vertices v = (v0, v1, v2); the constant albedo where the scene has no varying one."""
    if not any(m.corner_albedo is not None or m.albedo_texture is not None for m in scene.meshes):
        return constant  # the common case: no tables built, the kernels unchanged
    tables = AlbedoTables.of_scene(scene)
    b1, b2 = barycentrics(position, v[0], v[1], v[2])
    return surface_albedo(tables, mesh, prim, b1, b2, constant, active)


def shading_emission(scene: Scene, mesh, prim, position, v, constant, active):
    """The radiance a camera sees on an emissive mesh at `position`: its emission (`constant`)
    times its emission texture at the hit's uv (surface_albedo's lookup without corner colours)."""
    if not any(m.emission_texture is not None for m in scene.meshes):
        return constant
    tables = AlbedoTables.build(
        [(None, m.uvs, m.emission_texture) for m in scene.meshes],
        [(t.pixels, t.wrap_s, t.wrap_t) for t in scene.textures],
    )
    b1, b2 = barycentrics(position, v[0], v[1], v[2])
    return surface_albedo(tables, mesh, prim, b1, b2, constant, active)


def run_albedo_vectors(doc: dict) -> list[dict]:
    """One {"rgb"} per case of tests/vectors/albedo.json, one case per lane."""
    cases = doc["cases"]
    textures = [
        (np.array(t["pixels"], np.float32).reshape(t["height"], t["width"], 3), t["wrap_s"], t["wrap_t"])
        for t in doc["textures"]
    ]
    tables = AlbedoTables.build([(c["corner_albedo"], c["uvs"], c["texture"]) for c in cases], textures)
    n = len(cases)
    col = lambda f: mi.Float(np.array([f(c) for c in cases] + [0.0], np.float32))  # noqa: E731
    lane = dr.arange(mi.UInt32, n + 1)
    constant = V3(*[col(lambda c, k=k: c["albedo"][k]) for k in range(3)])
    out = surface_albedo(
        tables,
        lane,
        mi.UInt32(0),
        col(lambda c: c["barycentrics"][1]),
        col(lambda c: c["barycentrics"][2]),
        constant,
        lane < n,
    )
    dr.eval(out)
    rgb = np.stack([out.x.numpy(), out.y.numpy(), out.z.numpy()], -1)[:n]
    return [{"rgb": [float(x) for x in r]} for r in rgb]


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: python -m renderers.mitsuba.albedo FILE.json")
    with open(sys.argv[1]) as f:
        print(json.dumps(run_albedo_vectors(json.load(f))))
