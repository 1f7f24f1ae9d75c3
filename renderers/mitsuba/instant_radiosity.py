"""Instant radiosity (docs/methods.md): the VPLs of a frame, traced wavefront-style with the
meshes-only geometry scene's ray_intersect, step for step as renderers/embree/src/instant_radiosity.cpp.

Path i of frame sf draws u0..u4 from pcg4d(i, sf, kVplSeed, Stream::Vpl): an emitter by the alias
table (u0), a point on it (u1, u2), a direction (u3, u4): cosine about the emitter normal for area
emitters, uniform on the sphere for point lights; distant lights deposit none. One closest-hit
bounce against the meshes; at the hit a VPL (type 6) with the normal facing the incoming path and
intensity flux * albedo / pi, flux = Le pi A / (pick count) (area) or I 4 pi / (pick count) (point),
power = luminance(intensity) * pi. VPLs with power > 0 follow the scene's emitters in path order.
"""

from __future__ import annotations

import numpy as np

from core.ir import Scene

from .albedo import shading_albedo
from .emitters import (
    DISK,
    POINT,
    RECT,
    SPHERE,
    TRIANGLE,
    VPL,
    EmitterTable,
    scene_link_masks,
    scene_textures,
    shaping_factor,
)
from .env import load
from .passes import padded
from .rng import Rng
from .scene import world_positions
from .vec import INV_PI, PI, TWO_PI, V3, cross, dot, length, luminance, max_abs, normalize, scale, select3

mi, dr, _variant, _ = load()

VPL_SEED = 0x5EED  # instant_radiosity.h kVplSeed: VPLs are part of the scene, not of a seed


def cosine_direction(n, u, v):
    r, phi = dr.sqrt(u), TWO_PI * v
    x, y, z = r * dr.cos(phi), r * dr.sin(phi), dr.sqrt(dr.maximum(0.0, 1.0 - u))
    t = select3(dr.abs(n.x) > 0.5, normalize(cross(n, V3(0, 1, 0))), normalize(cross(n, V3(1, 0, 0))))
    b = cross(n, t)
    return normalize(scale(t, x) + scale(b, y) + scale(n, z))


def uniform_sphere(u, v):
    z = 1.0 - 2.0 * u
    r, phi = dr.sqrt(dr.maximum(0.0, 1.0 - z * z)), TWO_PI * v
    return V3(r * dr.cos(phi), r * dr.sin(phi), z)


def frame_records(
    scene: Scene, sf: int, records: np.ndarray, geometry, table: EmitterTable | None = None
) -> tuple[np.ndarray, int]:
    """(the frame's emitter records followed by its VPLs, light-path rays traced). `geometry` is
    (mi.Scene, [mi.Mesh in IR order]) of scene frame sf (passes.Frame / scene.geometry_scene);
    `table`: the EmitterTable of `records`, when the caller has it."""
    records = np.asarray(records, np.float32).reshape(-1, 32)
    if scene.vpl is None or not scene.meshes:
        return records, 0
    paths = int(scene.vpl.count)
    E = (
        table
        if table is not None
        else EmitterTable(records, textures=scene_textures(scene), link_masks=scene_link_masks(scene))
    )
    if not E.usable:
        return records, 0
    mscene, shapes = geometry
    idx = dr.arange(mi.UInt32, paths)
    rng = Rng(VPL_SEED, sf, idx, "vpl")
    u0, u1, u2, u3, u4 = (rng.next() for _ in range(5))
    e, u, v = E.sample(u0, u1, u2)
    active = e >= 0
    origin, t, centre = E.point_on(e, u, v, active)
    power, measure = E._g(E.power, e, active), E._g(E.measure, e, active)
    n_e, radiance = E._g(E.n, e, active), E.radiance_at(e, u, v, active)
    pick = power / E._total
    area = (t == RECT) | (t == DISK) | (t == TRIANGLE) | (t == SPHERE)
    point = t == POINT
    active &= area | point
    normal = select3(t == SPHERE, normalize(origin - centre), n_e)
    normal = select3(area, normal, V3(0, 0, 0))
    direction = select3(area, cosine_direction(normal, u3, u4), uniform_sphere(u3, u4))
    k = dr.select(area, (PI * measure) / (pick * float(paths)), (4.0 * PI) / (pick * float(paths)))
    flux = scale(radiance, k)
    sh = shaping_factor(
        E._g(E.axis, e, active),
        E._g(E.cutoff, e, active),
        E._g(E.start, e, active),
        E._g(E.focus, e, active),
        E._g(E.tint, e, active),
        E._g(E.shaped, e, active),
        direction,
    )
    flux = V3(flux.x * sh.x, flux.y * sh.y, flux.z * sh.z)
    rays = int(dr.count(active)[0])

    o = origin + scale(normal, 1e-5 * (1.0 + max_abs(origin)))
    ray = mi.Ray3f(mi.Point3f(o), mi.Vector3f(direction))
    ray.maxt = 1e30
    si = mscene.ray_intersect(ray, ray_flags=mi.RayFlags.Minimal, coherent=False, active=active)
    hit = active & si.is_valid()
    mesh = dr.full(mi.Int32, -1, paths)
    for i, shape in enumerate(shapes):
        mesh = dr.select(si.shape == mi.ShapePtr(shape), i, mesh)
    hit &= mesh >= 0
    safe_mesh = mi.UInt32(dr.maximum(mesh, 0))
    # The triangle's normal from the IR's winding and the frame's world positions, as the C++.
    world = [world_positions(m, sf) for m in scene.meshes]
    offsets = np.cumsum([0] + [len(w) for w in world])[:-1]
    tri_offsets = np.cumsum([0] + [len(m.indices) for m in scene.meshes])[:-1]
    verts = np.concatenate(world)
    faces = np.concatenate([m.indices.astype(np.int64) + o for m, o in zip(scene.meshes, offsets)])
    vx = mi.Vector3f(mi.Float(verts[:, 0]), mi.Float(verts[:, 1]), mi.Float(verts[:, 2]))
    fidx = mi.UInt32(faces.ravel().astype(np.uint32))
    tri = dr.gather(mi.UInt32, mi.UInt32(padded(tri_offsets.astype(np.uint32))), safe_mesh, hit) + mi.UInt32(
        si.prim_index
    )
    w = [dr.gather(mi.Vector3f, vx, dr.gather(mi.UInt32, fidx, 3 * tri + j, hit), hit) for j in range(3)]
    n = normalize(cross(w[1] - w[0], w[2] - w[0]))
    hit &= length(n) != 0
    n = select3(dot(n, direction) > 0, -n, n)
    albedo = padded(np.array([m.albedo for m in scene.meshes], dtype=np.float32).reshape(-1, 3))
    A = dr.gather(mi.Vector3f, mi.Vector3f(*[mi.Float(albedo[:, c]) for c in range(3)]), safe_mesh, hit)
    p = origin + scale(direction, si.t)
    A = shading_albedo(scene, safe_mesh, mi.UInt32(si.prim_index), p, w, A, hit)  # as the G-buffer's
    intensity = scale(V3(flux.x * A.x, flux.y * A.y, flux.z * A.z), INV_PI)
    vpl_power = luminance(intensity) * PI
    made = hit & (vpl_power > 0)
    dr.eval(p, n, intensity, vpl_power, made)
    keep = np.flatnonzero(made.numpy())
    out = np.zeros((len(keep), 32), np.float32)
    out[:, 0] = VPL
    for col, vec in ((1, p), (10, n), (13, intensity)):
        for c, comp in enumerate((vec.x, vec.y, vec.z)):
            out[:, col + c] = comp.numpy()[keep]
    out[:, 18] = vpl_power.numpy()[keep]
    out[:, 19] = np.float32(-1000000.0) - keep.astype(np.float32)
    return np.concatenate([records, out]), rays


def vpl_sum(scene: Scene, sf: int, geometry, max_lanes: int = 1 << 20):
    """Sum over every VPL of f_q(vpl) * V at each pixel's primary hit (pixel centre): the exact
    value of the VPLs' share of the direct light, no sampling. f is this project's evaluation
    (emitters.py, the clamped geometry term); V is Mitsuba's ray_test on the geometry scene.
    Returns (rgb (H, W, 3) float64, shadow rays traced, light-path rays, VPL count)."""
    from core.emitters import emitter_records

    from .passes import Frame, Tracer, gbuffer

    W, H = scene.resolution
    N = W * H
    base = np.asarray(emitter_records(scene, sf), np.float32).reshape(-1, 32)
    records, path_rays = frame_records(scene, sf, base, geometry)
    first, count = len(base), len(records) - len(base)
    out = np.zeros((N, 3))
    if count == 0:
        return out.reshape(H, W, 3), 0, path_rays, 0
    E = EmitterTable(records, scene.vpl.clamp, textures=scene_textures(scene), link_masks=scene_link_masks(scene))
    fr = Frame(scene, sf, geometry)
    S = gbuffer(scene, fr)
    tracer = Tracer()
    chunk = max(1, min(count, max_lanes // max(N, 1)))
    for j0 in range(first, first + count, chunk):
        m = min(chunk, first + count - j0)
        lane = dr.arange(mi.UInt32, N * m)
        pix = lane // m
        s = S.gather(pix, mi.Bool(True))
        e = mi.Int32(lane % m) + j0
        z = dr.zeros(mi.Float, N * m)
        c = E.evaluate(s, e, z, z, s.valid)
        vis = tracer.visible(fr.geometry, s.position, s.normal, c.to_light, c.distance, s.valid & (c.p_hat > 0))
        ok = s.valid & (c.p_hat > 0) & vis
        f = select3(ok, c.f, V3(0, 0, 0))
        dr.eval(f)
        x = np.stack([f.x.numpy(), f.y.numpy(), f.z.numpy()], -1).astype(np.float64).reshape(N, m, 3)
        out += x.sum(axis=1)
    return out.reshape(H, W, 3), tracer.rays, path_rays, count
