"""The frame loop of METHODS.md in Dr.Jit, wavefront style over all pixels, pass by pass as
renderers/embree/src/frame_loop.cpp: G-buffer (scene.ray_intersect), initial RIS, [initial ray],
temporal reuse with reprojection, spatial reuse, [schedule rays], shade. Shadow rays are
scene.ray_test on the geometry scene (meshes only: UsdLux lights are not geometry) and are
counted as the active lanes of each ray_test call."""
from __future__ import annotations

import time
from dataclasses import dataclass, fields

import numpy as np

from pipeline.emitters import emitter_records
from pipeline.ir import Scene
from renderers.method_table import methods

from .albedo import shading_albedo
from .emitters import EmitterTable
from .env import load
from .reservoirs import Reservoir, combine, ris_W, ris_candidate
from .rng import Rng
from .scene import geometry_scene, world_positions
from .vec import (TWO_PI, V3, affine_point, affine_point_gathered, cross, dot, inverse_affine, max_abs,
                  normalize, opaque_matrix, scale, select3)

mi, dr, _variant, _ = load()

# method -> (initial visibility, discard invisible initial, combine, carry rgb, trace final),
# read from the method table (renderers/method_table.json) that the native backends compile in.
METHOD_SWITCHES = {
    m.id: (m.initial_visibility, m.discard_invisible_initial, None if m.combine == "none" else m.combine,
           m.carry_rgb, m.trace_final_visibility)
    for m in methods().values() if not m.reference}


@dataclass
class Surface:
    valid: object
    position: object
    normal: object
    albedo: object
    emission: object
    view_depth: object
    mesh: object
    local_position: object

    def gather(self, index, active) -> Surface:
        out = {}
        for f in fields(self):
            x = getattr(self, f.name)
            out[f.name] = dr.gather(type(x), x, index, active)
        out["valid"] = out["valid"] & active
        return Surface(**out)

    def evaluated(self) -> Surface:
        dr.eval(*[getattr(self, f.name) for f in fields(self)])
        return self


class Camera:
    """gbuffer.cpp Camera: directions through pixel positions, projection of world points."""

    def __init__(self, scene: Scene, frame: int):
        self.to_world = scene.camera.to_world[frame]
        self.to_camera = inverse_affine(self.to_world)
        self.tan = float(np.float32(scene.camera.tan_half_fov_y))
        self.W, self.H = scene.resolution
        self.aspect = float(np.float32(self.W) / np.float32(self.H))
        self.origin = V3(*[dr.opaque(mi.Float, float(np.float32(x))) for x in self.to_world[:3, 3]])

    def direction(self, px, py):
        x = (2.0 * px / float(self.W) - 1.0) * self.tan * self.aspect
        y = (1.0 - 2.0 * py / float(self.H)) * self.tan
        m = opaque_matrix(self.to_world)
        X, Y, Z = mi.Float64(x), mi.Float64(y), mi.Float64(-1.0)
        v = V3(*[mi.Float(X * m[r][0] + Y * m[r][1] + Z * m[r][2]) for r in range(3)])
        return normalize(v)

    def project(self, world):
        c = affine_point(self.to_camera, world)
        depth = -c.z
        px = (c.x / depth / (self.tan * self.aspect) + 1.0) * 0.5 * float(self.W)
        py = (1.0 - c.y / depth / self.tan) * 0.5 * float(self.H)
        ok = (c.z < 0) & dr.isfinite(px) & dr.isfinite(py)
        return ok, px, py, depth


def padded(a: np.ndarray) -> np.ndarray:
    """Per-mesh tables get one padding row (a width-1 array would be a JIT literal: a recompile
    per scene or frame instead of a cached kernel)."""
    return np.concatenate([a, np.zeros((1,) + a.shape[1:], a.dtype)])


def lround(v):
    """std::lround (half away from zero), exact in float."""
    t = dr.trunc(v)
    frac = v - t
    return mi.Int32(dr.select(dr.abs(frac) >= 0.5, t + dr.sign(v), t))


class Frame:
    """What one frame needs: its geometry scene, camera, emitters and G-buffer."""

    def __init__(self, scene: Scene, frame: int, geometry=None):
        self.frame = frame
        self.geometry, self.shapes = geometry if geometry is not None else geometry_scene(scene, frame)
        self.camera = Camera(scene, frame)
        self.world = [world_positions(m, frame) for m in scene.meshes]
        self.to_world = [m.to_world[frame] for m in scene.meshes]


class Tracer:
    """Counted shadow rays (tracer.cpp visible) against a geometry scene."""

    def __init__(self):
        self.rays = 0

    def visible(self, geometry, x, n, to_light, distance, active):
        eps = 1e-5 * (1.0 + max_abs(x))
        o = x + scale(n, eps)
        finite = dr.isfinite(distance)
        end = x + scale(to_light, dr.select(finite, distance, 0.0))
        tfar = dr.select(finite, distance - eps - 1e-5 * (1.0 + max_abs(end)), dr.inf)
        trace = active & (tfar > 0)
        ray = mi.Ray3f(mi.Point3f(o), mi.Vector3f(to_light))
        ray.maxt = dr.select(trace, tfar, 1.0)
        occluded = geometry.ray_test(ray, trace)
        self.rays += int(dr.count(active)[0])   # measured: the active lanes of this ray_test
        return ~(occluded & trace)


def gbuffer(scene: Scene, fr: Frame) -> Surface:
    W, H = scene.resolution
    n = W * H
    idx = dr.arange(mi.UInt32, n)
    px, py = mi.Float(idx % W) + 0.5, mi.Float(idx // W) + 0.5
    d = fr.camera.direction(px, py)
    ray = mi.Ray3f(mi.Point3f(fr.camera.origin), mi.Vector3f(d))
    ray.maxt = float(scene.camera.far)
    si = fr.geometry.ray_intersect(ray, ray_flags=mi.RayFlags.Minimal, coherent=True)
    valid = si.is_valid() & (si.t >= float(scene.camera.near))
    mesh = dr.full(mi.Int32, -1, n)
    for i, shape in enumerate(fr.shapes):
        mesh = dr.select(si.shape == mi.ShapePtr(shape), i, mesh)
    valid &= mesh >= 0
    prim = mi.UInt32(si.prim_index)
    # The front face from the IR's winding (tracer's world positions), as gbuffer.cpp.
    offsets = np.cumsum([0] + [len(w) for w in fr.world])[:-1]
    tri_offsets = np.cumsum([0] + [len(m.indices) for m in scene.meshes])[:-1]
    verts = np.concatenate(fr.world) if fr.world else np.zeros((1, 3), np.float32)
    faces = (np.concatenate([m.indices.astype(np.int64) + o for m, o in zip(scene.meshes, offsets)])
             if scene.meshes else np.zeros(3, np.int64))   # no geometry: every pixel misses
    vx = mi.Vector3f(mi.Float(verts[:, 0]), mi.Float(verts[:, 1]), mi.Float(verts[:, 2]))
    fidx = mi.UInt32(faces.ravel().astype(np.uint32))
    safe_mesh = mi.UInt32(dr.maximum(mesh, 0))
    tri = dr.gather(mi.UInt32, mi.UInt32(padded(tri_offsets.astype(np.uint32))), safe_mesh, valid) + prim
    v = [dr.gather(mi.Vector3f, vx, dr.gather(mi.UInt32, fidx, 3 * tri + k, valid), valid) for k in range(3)]
    front = normalize(cross(v[1] - v[0], v[2] - v[0]))
    left = mi.Bool(padded(np.array([m.left_handed for m in scene.meshes], dtype=bool)))
    front = select3(dr.gather(mi.Bool, left, safe_mesh, valid), -front, front)
    valid &= dot(front, front) > 0
    facing = dot(front, d) < 0
    position = fr.camera.origin + scale(d, si.t)
    normal = select3(facing, front, -front)
    albedo = padded(np.array([m.albedo for m in scene.meshes], dtype=np.float32).reshape(-1, 3))
    emission = padded(np.array([m.emission for m in scene.meshes], dtype=np.float32).reshape(-1, 3))
    A = dr.gather(mi.Vector3f, mi.Vector3f(*[mi.Float(albedo[:, c]) for c in range(3)]), safe_mesh, valid)
    A = shading_albedo(scene, safe_mesh, prim, position, v, A, valid)   # corner colours x texture (albedo.py)
    E = dr.gather(mi.Vector3f, mi.Vector3f(*[mi.Float(emission[:, c]) for c in range(3)]), safe_mesh, valid)
    E = select3(facing, E, V3(0, 0, 0))
    to_local = padded(np.stack([inverse_affine(m) for m in fr.to_world]) if fr.to_world else np.eye(4)[None])
    rows = [[dr.gather(mi.Float64, mi.Float64(to_local[:, r, c]), safe_mesh, valid) for c in range(4)]
            for r in range(3)]
    local = affine_point_gathered(rows, position)
    view_depth = -affine_point(fr.camera.to_camera, position).z
    z3 = V3(0, 0, 0)
    s = Surface(valid, select3(valid, position, z3), select3(valid, normal, z3), select3(valid, A, z3),
                select3(valid, E, z3), dr.select(valid, view_depth, 0.0), dr.select(valid, mesh, -1),
                select3(valid, local, z3))
    return s.evaluated()


def similar(a: Surface, b: Surface, normal_threshold, depth_threshold):
    return (a.valid & b.valid & (dot(a.normal, b.normal) >= normal_threshold)
            & (dr.abs(a.view_depth - b.view_depth) <= depth_threshold * a.view_depth))


class FrameLoop:
    """renderSequence for the methods (the reference is reference.py)."""

    def __init__(self, scene: Scene, method: str, params: dict, seed: int):
        self.scene, self.method, self.P, self.seed = scene, method, params, int(seed)
        (self.initial_visibility, self.discard_invisible, self.combine_mode, self.carry_rgb,
         self.trace_final) = METHOD_SWITCHES[method]
        self.W, self.H = scene.resolution
        self.N = self.W * self.H
        self.stored = Reservoir.empty_of(self.N)
        self.prev = None            # (Frame, Surface, EmitterTable, scene frame)
        self.geometry_cache = {}
        self.animated = any(m.animated for m in scene.meshes)
        vpl = scene.vpl
        self.vpl_clamp = vpl.clamp if vpl else 10.0
        self.light_path_rays = 0    # instant radiosity paths of the last frame (not shadow rays)
        from pipeline.environment import environment_table
        self.texels = environment_table(scene)   # dome texels and their alias table, once

    def _geometry(self, sf):
        key = sf if self.animated else 0
        if key not in self.geometry_cache:
            self.geometry_cache.clear() if self.animated else None
            self.geometry_cache[key] = geometry_scene(self.scene, sf)
        return self.geometry_cache[key]

    def trace_visibility(self, tracer, fr, s, r: Reservoir, E, active, px, py):
        """A fresh shadow ray from s to r's sample where active: vbar, C, age and origin become exact."""
        c = E.evaluate(s, r.e, r.u, r.v, active)
        ray = active & (c.p_hat > 0)
        v = tracer.visible(fr.geometry, s.position, s.normal, c.to_light, c.distance, ray) & ray
        inv = 1.0 / c.p_hat
        C = select3(v, V3(c.f.x * inv, c.f.y * inv, c.f.z * inv), V3(0, 0, 0))
        out = r.replace(vbar=dr.select(v, 1.0, 0.0), C=C, age=mi.Int32(0), ox=px, oy=py)
        return Reservoir.where(active, out, r), c

    def render_frame(self, f: int):
        scene, P, seed = self.scene, self.P, self.seed
        W, H, N = self.W, self.H, self.N
        sf = min(f, scene.frames - 1)
        sf_prev = max(0, min(f - 1, scene.frames - 1))
        ms = {}
        t0 = time.perf_counter()
        fr = Frame(scene, sf, self._geometry(sf))
        ms["bvh"] = (time.perf_counter() - t0) * 1e3
        t0 = time.perf_counter()
        records = emitter_records(scene, sf)
        self.light_path_rays = 0
        if scene.vpl is not None:
            from .instant_radiosity import frame_records
            records, self.light_path_rays = frame_records(scene, sf, records, (fr.geometry, fr.shapes))
        E = EmitterTable(records, self.vpl_clamp, self.texels)
        ms["emitters"] = (time.perf_counter() - t0) * 1e3
        t0 = time.perf_counter()
        S = gbuffer(scene, fr)
        if E.domes:   # a camera ray that misses sees the domes (gbuffer.cpp addBackground)
            pix = dr.arange(mi.UInt32, N)
            d = fr.camera.direction(mi.Float(pix % W) + 0.5, mi.Float(pix // W) + 0.5)
            S.emission = select3(S.valid, S.emission, E.background(d))
        ms["gbuffer"] = (time.perf_counter() - t0) * 1e3
        idx = dr.arange(mi.UInt32, N)
        xi, yi = mi.Int32(idx % W), mi.Int32(idx // W)
        px, py = mi.Float(xi), mi.Float(yi)
        rays = {}

        # --- initial RIS ---------------------------------------------------------------------
        t0 = time.perf_counter()
        tracer = Tracer()
        rng = Rng(seed, f, idx, "initial")
        m_init = int(P["m_init"])
        w_sum = mi.Float(0)
        sel_e, sel_u, sel_v, sel_p = dr.full(mi.Int32, -1, N), mi.Float(0), mi.Float(0), mi.Float(0)
        for _j in range(m_init):
            u0, u1, u2, us = rng.next(), rng.next(), rng.next(), rng.next()
            e, u, v = E.sample(u0, u1, u2)
            pdf = E.source_pdf(e, u, v)
            p_hat = E.evaluate(S, e, u, v).p_hat
            w_sum, take = ris_candidate(w_sum, p_hat, pdf, m_init, us, e >= 0)
            sel_e, sel_u, sel_v, sel_p = (dr.select(take, e, sel_e), dr.select(take, u, sel_u),
                                          dr.select(take, v, sel_v), dr.select(take, p_hat, sel_p))
        z = dr.zeros(mi.Float, N)
        Wr = ris_W(w_sum, sel_p)
        canonical = Reservoir(sel_e, sel_u, sel_v, Wr, dr.full(mi.Float, 1.0, N), z, V3(z, z, z),
                              dr.zeros(mi.Int32, N), dr.full(mi.Float, -1.0, N), dr.full(mi.Float, -1.0, N))
        canonical = canonical.clear_sample(~((Wr > 0) & dr.isfinite(Wr)))
        canonical = Reservoir.where(S.valid, canonical, Reservoir.empty_of(N))
        if self.initial_visibility:
            canonical, _ = self.trace_visibility(tracer, fr, S, canonical, E, S.valid & ~canonical.empty(), px, py)
            if self.discard_invisible:
                canonical = canonical.clear_sample(S.valid & (canonical.vbar == 0))
        canonical.evaluated()
        rays["initial"] = tracer.rays
        ms["initial"] = (time.perf_counter() - t0) * 1e3

        # --- temporal ------------------------------------------------------------------------
        t0 = time.perf_counter()
        temporal = canonical
        wis = self.combine_mode == "wis"
        if self.prev is not None and int(P["temporal"]):
            pfr, PS, PE = self.prev
            safe_mesh = mi.UInt32(dr.maximum(S.mesh, 0))
            xf = padded(np.stack([m.to_world[sf_prev] for m in scene.meshes]) if scene.meshes else np.eye(4)[None])
            rows = [[dr.gather(mi.Float64, mi.Float64(xf[:, r, c]), safe_mesh, S.valid) for c in range(4)]
                    for r in range(3)]
            x_prev = affine_point_gathered(rows, S.local_position)
            ok, ppx, ppy, depth = pfr.camera.project(x_prev)
            qx, qy = mi.Int32(dr.floor(ppx)), mi.Int32(dr.floor(ppy))
            ok &= S.valid & (qx >= 0) & (qy >= 0) & (qx < W) & (qy < H)
            q = mi.UInt32(dr.select(ok, qy * W + qx, 0))
            ps = PS.gather(q, ok)
            nt, dt = float(np.float32(P["normal_threshold"])), float(np.float32(P["depth_threshold"]))
            ok &= (ps.valid & (ps.mesh == S.mesh) & (dot(ps.normal, S.normal) >= nt)
                   & ~(dr.abs(depth - ps.view_depth) > dt * ps.view_depth))
            t = self.stored.gather(q, ok)
            ok &= t.finite()
            t = t.replace(M=dr.minimum(t.M, float(P["m_cap"]) * dr.maximum(canonical.M, 1.0)), age=t.age + 1,
                          ox=t.ox + mi.Float(xi - qx), oy=t.oy + mi.Float(yi - qy))
            trng = Rng(seed, f, idx, "temporal")
            u_sel = [trng.next(), trng.next()]
            cands, member = [canonical, t], [mi.Bool(True), ok]
            domains = [(S, E), (ps, PE)]
            p = self.targets(cands, member, domains)
            combined = combine(cands, member, p, u_sel, P["mis"], wis)
            temporal = Reservoir.where(ok, combined, canonical)
        temporal.evaluated()
        ms["temporal"] = (time.perf_counter() - t0) * 1e3

        # --- spatial -------------------------------------------------------------------------
        t0 = time.perf_counter()
        tracer = Tracer()
        spatial = temporal
        K = int(P["spatial_k"])
        if K > 0:
            srng = Rng(seed, f, idx, "spatial")
            sched = Rng(seed, f, idx, "schedule")
            radius_px = float(np.float32(P["spatial_radius"]))
            nt, dt = float(np.float32(P["normal_threshold"])), float(np.float32(P["depth_threshold"]))
            cands, member, domains = [temporal], [mi.Bool(True)], [(S, E)]
            trace_spatial = self.combine_mode is not None
            for _k in range(K):
                radius = radius_px * dr.sqrt(srng.next())
                phi = TWO_PI * srng.next()
                u_sched = sched.next()
                nx, ny = xi + lround(radius * dr.cos(phi)), yi + lround(radius * dr.sin(phi))
                ok = S.valid & ~((nx == xi) & (ny == yi)) & (nx >= 0) & (ny >= 0) & (nx < W) & (ny < H)
                nidx = mi.UInt32(dr.select(ok, ny * W + nx, 0))
                ns = S.gather(nidx, ok)
                ok &= similar(S, ns, nt, dt)
                r = temporal.gather(nidx, ok)
                if trace_spatial:
                    need = self.needs_ray(r, px, py, u_sched)
                    r, _ = self.trace_visibility(tracer, fr, S, r, E, ok & ~r.empty() & need, px, py)
                r = r.evaluated()
                cands.append(r)
                member.append(ok)
                domains.append((ns, E))
            # uSelect: one draw per member, in set order (per-lane counters past the 2K draws)
            base = 2 * K
            srng_index = mi.UInt32(base)
            u_sel = []
            for i in range(len(cands)):
                srng.index = srng_index
                u_sel.append(srng.next())
                srng_index = dr.select(member[i], srng_index + 1, srng_index)
            p = self.targets(cands, member, domains)
            combined = combine(cands, member, p, u_sel, P["mis"], wis)
            count = mi.Int32(0)
            for i in range(1, len(cands)):
                count += dr.select(member[i], 1, 0)
            spatial = Reservoir.where(S.valid & (count > 0), combined, temporal)
        spatial.evaluated()
        rays["spatial"] = tracer.rays
        ms["spatial"] = (time.perf_counter() - t0) * 1e3

        # --- shade ---------------------------------------------------------------------------
        t0 = time.perf_counter()
        tracer = Tracer()
        r = spatial
        has = S.valid & ~r.empty()
        c = E.evaluate(S, r.e, r.u, r.v, has)
        if self.trace_final:
            r, _ = self.trace_visibility(tracer, fr, S, r, E, has, px, py)
            add = scale(c.f, r.W * r.vbar)
        elif self.carry_rgb:
            add = scale(r.C, c.p_hat * r.W)
        else:
            add = scale(c.f, r.W * r.vbar)
        color = S.emission + select3(has, add, V3(0, 0, 0))
        r.evaluated()
        dr.eval(color)
        rays["final"] = tracer.rays
        ms["shade"] = (time.perf_counter() - t0) * 1e3
        self.stored = r
        self.prev = (fr, S, E)
        img = {"rgb": np.stack([color.x.numpy(), color.y.numpy(), color.z.numpy()], -1).reshape(H, W, 3),
               "vbar": r.vbar.numpy().reshape(H, W), "W": r.W.numpy().reshape(H, W),
               "M": r.M.numpy().reshape(H, W)}
        return img, ms, rays

    def needs_ray(self, r: Reservoir, px, py, u_sched):
        rule = self.P["rays"]
        if rule == "spatial":
            return mi.Bool(True)
        if rule == "fraction":
            return u_sched < float(np.float32(self.P["spatial_fraction"]))
        dx, dy = r.ox - px, r.oy - py
        reusable = (r.age > 0) & (r.age <= int(self.P["max_age"])) & (
            dr.sqrt(dx * dx + dy * dy) < float(np.float32(self.P["max_distance"])))
        return ~reusable

    def targets(self, cands, member, domains):
        """p[i][k] = p_hat_k(y_i): candidate i's sample at candidate k's surface and emitters."""
        n = len(cands)
        mis = self.P["mis"]
        p = [[mi.Float(0)] * n for _ in range(n)]
        for i in range(n):
            live = member[i] & ~cands[i].empty()
            for k in range(n):
                if k != 0 and mis == "1/M":
                    continue
                if mis == "pairwise" and k != 0 and k != i and i != 0:
                    continue
                s, E = domains[k]
                ph = E.evaluate(s, cands[i].e, cands[i].u, cands[i].v, live & member[k]).p_hat
                p[i][k] = dr.select(live & member[k], ph, 0.0)
        return p
