"""The frame loop of the method spec in Dr.Jit, wavefront style over all pixels, one function per
pass as renderers/embree/src/frame_loop.cpp and the Vulkan shaders: gbuffer (scene.ray_intersect),
initial_pass (sample_initial: risCandidate, risW; [initial ray]), temporal_pass (reprojection,
evaluate_targets, combine), spatial_pass (neighbours, spatial_needs_ray, combine), shade_pass;
the names are the C++ and GLSL ones (sampleInitial, traceVisibility, evaluateTargets,
spatialNeedsRay; reservoirs.combine is resampleWithTargets / combineWithTargets). Shadow rays
are scene.ray_test on the geometry scene (meshes only: UsdLux lights are not geometry) and are
counted as the active lanes of each ray_test call. State between passes is named: GBuffer, EmitterTable (emitters.py),
Reservoir (reservoirs.py), FrameState, PreviousFrame."""

from __future__ import annotations

import time
from contextlib import contextmanager
from dataclasses import dataclass, fields

import numpy as np

from core.emitters import emitter_records
from core.ir import Scene
from core.method_table import methods

from .albedo import shading_albedo, shading_emission
from .emitters import EmitterTable, scene_link_masks, scene_textures
from .env import load
from .reservoirs import Reservoir, combine, ris_candidate, ris_W
from .rng import Rng
from .scene import geometry_scene, world_positions
from .vec import (
    TWO_PI,
    V3,
    affine_point,
    affine_point_gathered,
    cross,
    dot,
    inverse_affine,
    max_abs,
    normalize,
    opaque_matrix,
    scale,
    select3,
)

mi, dr, _variant, _ = load()


@dataclass(frozen=True)
class MethodSwitches:
    """What a method turns on: its row of the method table."""

    initial_visibility: bool  # trace the initial candidate's shadow ray
    discard_invisible_initial: bool  # bitterli2020: drop an occluded initial sample
    combine: str | None  # visibility through resampling: None, "selected" or "wis"
    carry_rgb: bool  # tokuyoshi2024-rgb: shade with the carried RGB C
    trace_final: bool  # trace the final sample's shadow ray in shade


# From the method table (core/method_table.json), which the native backends compile in.
METHOD_SWITCHES = {
    m.id: MethodSwitches(
        m.initial_visibility,
        m.discard_invisible_initial,
        None if m.combine == "none" else m.combine,
        m.carry_rgb,
        m.trace_final_visibility,
    )
    for m in methods().values()
    if not m.reference
}


@dataclass
class GBuffer:
    """Per-pixel primary hits (gbuffer.cpp Surface), one array per field: what the passes read."""

    valid: object
    position: object
    normal: object
    albedo: object
    emission: object
    view_depth: object
    mesh: object
    local_position: object

    def gather(self, index, active) -> GBuffer:
        out = {}
        for f in fields(self):
            x = getattr(self, f.name)
            out[f.name] = dr.gather(type(x), x, index, active)
        out["valid"] = out["valid"] & active
        return GBuffer(**out)

    def evaluated(self) -> GBuffer:
        dr.eval(*[getattr(self, f.name) for f in fields(self)])
        return self


class Camera:
    """gbuffer.cpp Camera: directions through pixel positions, projection of world points."""

    def __init__(self, scene: Scene, frame: int):
        self.to_world = scene.camera.to_world[frame]
        self.to_camera = inverse_affine(self.to_world)
        tan, shift_x, shift_y = scene.camera.lens_at(frame)
        self.tan = float(np.float32(tan))
        self.shift_x, self.shift_y = float(np.float32(shift_x)), float(np.float32(shift_y))
        self.orthographic = scene.camera.orthographic  # parallel rays from the view window
        self.W, self.H = scene.resolution
        self.aspect = float(np.float32(self.W) / np.float32(self.H))
        self.origin = V3(*[dr.opaque(mi.Float, float(np.float32(x))) for x in self.to_world[:3, 3]])

    def _window(self, px, py):
        x = (2.0 * px / float(self.W) - 1.0 + self.shift_x) * self.tan * self.aspect
        y = (1.0 - 2.0 * py / float(self.H) + self.shift_y) * self.tan
        return mi.Float64(x), mi.Float64(y)

    def direction(self, px, py):
        X, Y = self._window(px, py)
        if self.orthographic:
            X, Y = X * 0.0, Y * 0.0
        m = opaque_matrix(self.to_world)
        Z = mi.Float64(-1.0)
        v = V3(*[mi.Float(X * m[r][0] + Y * m[r][1] + Z * m[r][2]) for r in range(3)])
        return normalize(v)

    def origins(self, px, py):
        """Each pixel position's ray origin: the camera's position, or (orthographic) the view
        window's point M (x, y, 0)."""
        if not self.orthographic:
            return self.origin
        X, Y = self._window(px, py)
        m = opaque_matrix(self.to_world)
        return V3(*[mi.Float(X * m[r][0] + Y * m[r][1] + m[r][3]) for r in range(3)])

    def project(self, world):
        c = affine_point(self.to_camera, world)
        depth = -c.z
        divide = 1.0 if self.orthographic else depth  # parallel rays: no perspective divide
        px = (c.x / divide / (self.tan * self.aspect) - self.shift_x + 1.0) * 0.5 * float(self.W)
        py = (1.0 - c.y / divide / self.tan + self.shift_y) * 0.5 * float(self.H)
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


Surface = GBuffer  # emitters.py's `evaluate(surface, ...)` reads one


class Frame:
    """What one frame needs: its geometry scene, camera, emitters and G-buffer."""

    def __init__(self, scene: Scene, frame: int, geometry=None):
        self.frame = frame
        self.geometry, self.shapes = geometry if geometry is not None else geometry_scene(scene, frame)
        self.camera = Camera(scene, frame)
        self.world = [world_positions(m, frame) for m in scene.meshes]
        self.to_world = [m.to_world[frame] for m in scene.meshes]


def occluded_one_ray_at_a_time(geometry, ray, active):
    """scene.ray_test with every ray traced by Embree's single-ray code, as tracer.cpp's
    rtcOccluded1, so a ray's answer depends on the ray alone. Mitsuba's llvm variant hands Embree
    3 packets of the vector width (rtcOccluded4/8/16), whose hybrid traversal runs the packet
    intersector while more than a threshold of the packet's lanes are active (14 of 16, 5 or 7 of
    8, 3 of 4) and the single-ray one below it; the two round a hit's distance differently, so a
    hit within an ulp of tfar (a VPL's own floor, seen from the parallel ceiling, lies there under
    the offset rule of docs/methods.md) flipped with the neighbouring pixels' masks: measured on
    vpl_room, the same ray occluded in the spatial pass and visible in the shade pass. Tracing the
    even and the odd lanes apart leaves at most half of each packet active: single-ray mode from
    the root down for every packet width."""
    even = (dr.arange(mi.UInt32, dr.width(ray.maxt)) & 1) == 0
    occluded_even = geometry.ray_test(ray, active & even)
    occluded_odd = geometry.ray_test(ray, active & ~even)
    return dr.select(even, occluded_even, occluded_odd)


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
        occluded = occluded_one_ray_at_a_time(geometry, ray, trace)
        self.rays += int(dr.count(active)[0])  # measured: the active lanes of this ray_test
        return ~(occluded & trace)


# --- emitters: records and alias table once for what holds still ------------------------------


def holds_still(xforms: np.ndarray) -> bool:
    """Every frame's transform is exactly the first one (then the records cannot change)."""
    return bool((xforms == xforms[:1]).all())


class EmitterCache:
    """The `emitters` pass: the frame's emitter records (core/emitters.py) and their alias
    table on the device. Built once when no light and no mesh moves (mesh bounds set a distant
    light's power); otherwise the records are recomputed each frame, the table is kept when they
    are unchanged, and the alias table (Vose's loop in Python, the costly part) when the powers
    are. The frame's VPLs (the `vpl` pass) follow the base records, rebuilt each frame as Embree."""

    def __init__(self, scene: Scene, vpl_clamp: float):
        self.scene, self.vpl_clamp = scene, vpl_clamp
        self.static = all(holds_still(l.to_world) and l.radiance_frames is None for l in scene.lights) and all(
            holds_still(m.to_world) for m in scene.meshes
        )
        self.records: np.ndarray | None = None
        self.base: EmitterTable | None = None
        from core.environment import environment_table

        self.texels = environment_table(scene)  # dome texels and their alias table, once

    def table(self, sf: int) -> EmitterTable:
        if self.base is not None and self.static:
            return self.base
        records = emitter_records(self.scene, sf)
        if self.base is not None and np.array_equal(records, self.records):
            return self.base
        alias = None
        if self.base is not None and np.array_equal(records[:, 18], self.records[:, 18]):
            alias = self.base.alias_arrays
        self.records = records
        self.base = EmitterTable(
            records, self.vpl_clamp, self.texels, alias, scene_textures(self.scene), scene_link_masks(self.scene)
        )
        return self.base

    def with_vpls(self, sf: int, base: EmitterTable, geometry) -> tuple[EmitterTable, int]:
        """The frame's table with its VPLs appended, and the light-path rays traced for them."""
        from .instant_radiosity import frame_records

        records, rays = frame_records(self.scene, sf, self.records, geometry, base)
        table = EmitterTable(
            records,
            self.vpl_clamp,
            self.texels,
            textures=scene_textures(self.scene),
            link_masks=scene_link_masks(self.scene),
        )
        return table, rays


def gbuffer(scene: Scene, fr: Frame) -> Surface:
    W, H = scene.resolution
    n = W * H
    idx = dr.arange(mi.UInt32, n)
    px, py = mi.Float(idx % W) + 0.5, mi.Float(idx // W) + 0.5
    d = fr.camera.direction(px, py)
    origins = fr.camera.origins(px, py)
    ray = mi.Ray3f(mi.Point3f(origins), mi.Vector3f(d))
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
    faces = (
        np.concatenate([m.indices.astype(np.int64) + o for m, o in zip(scene.meshes, offsets)])
        if scene.meshes
        else np.zeros(3, np.int64)
    )  # no geometry: every pixel misses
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
    position = origins + scale(d, si.t)
    normal = select3(facing, front, -front)
    albedo = padded(np.array([m.albedo for m in scene.meshes], dtype=np.float32).reshape(-1, 3))
    emission = padded(np.array([m.emission for m in scene.meshes], dtype=np.float32).reshape(-1, 3))
    A = dr.gather(mi.Vector3f, mi.Vector3f(*[mi.Float(albedo[:, c]) for c in range(3)]), safe_mesh, valid)
    A = shading_albedo(scene, safe_mesh, prim, position, v, A, valid)  # corner colours x texture (albedo.py)
    E = dr.gather(mi.Vector3f, mi.Vector3f(*[mi.Float(emission[:, c]) for c in range(3)]), safe_mesh, valid)
    E = shading_emission(scene, safe_mesh, prim, position, v, E, valid)  # x emission texture (albedo.py)
    E = select3(facing, E, V3(0, 0, 0))
    to_local = padded(np.stack([inverse_affine(m) for m in fr.to_world]) if fr.to_world else np.eye(4)[None])
    rows = [
        [dr.gather(mi.Float64, mi.Float64(to_local[:, r, c]), safe_mesh, valid) for c in range(4)] for r in range(3)
    ]
    local = affine_point_gathered(rows, position)
    view_depth = -affine_point(fr.camera.to_camera, position).z
    z3 = V3(0, 0, 0)
    s = Surface(
        valid,
        select3(valid, position, z3),
        select3(valid, normal, z3),
        select3(valid, A, z3),
        select3(valid, E, z3),
        dr.select(valid, view_depth, 0.0),
        dr.select(valid, mesh, -1),
        select3(valid, local, z3),
    )
    return s.evaluated()


def similar(a: Surface, b: Surface, normal_threshold, depth_threshold):
    return (
        a.valid
        & b.valid
        & (dot(a.normal, b.normal) >= normal_threshold)
        & (dr.abs(a.view_depth - b.view_depth) <= depth_threshold * a.view_depth)
    )


# --- the frame's state between passes --------------------------------------------------------


@dataclass
class Pixels:
    """The pixel grid: linear index, integer and float coordinates."""

    index: object
    x: object
    y: object
    px: object
    py: object

    @classmethod
    def of(cls, W: int, H: int) -> Pixels:
        idx = dr.arange(mi.UInt32, W * H)
        xi, yi = mi.Int32(idx % W), mi.Int32(idx // W)
        return cls(idx, xi, yi, mi.Float(xi), mi.Float(yi))


@dataclass
class FrameState:
    """What the passes of one frame share: its geometry, G-buffer, emitters and pixel grid."""

    frame: int  # image frame (the random streams count these)
    scene_frame: int  # the stage's frame (held past its last time code)
    geometry: Frame
    gbuffer: GBuffer
    emitters: EmitterTable
    pixels: Pixels


@dataclass
class PreviousFrame:
    """The temporal pass's previous domain: last frame's geometry, G-buffer and emitters."""

    geometry: Frame
    gbuffer: GBuffer
    emitters: EmitterTable


@dataclass
class PassResult:
    reservoirs: Reservoir
    rays: int = 0


# --- the algebra shared by the passes ---------------------------------------------------------


def trace_visibility(tracer: Tracer, st: FrameState, r: Reservoir, active) -> Reservoir:
    """traceVisibility: a fresh shadow ray from the pixel's surface to r's sample where active;
    vbar, C, age and the origin pixel become exact."""
    s, E, pix = st.gbuffer, st.emitters, st.pixels
    c = E.evaluate(s, r.e, r.u, r.v, active)
    ray = active & (c.p_hat > 0)
    v = tracer.visible(st.geometry.geometry, s.position, s.normal, c.to_light, c.distance, ray) & ray
    inv = 1.0 / c.p_hat
    C = select3(v, V3(c.f.x * inv, c.f.y * inv, c.f.z * inv), V3(0, 0, 0))
    out = r.replace(vbar=dr.select(v, 1.0, 0.0), C=C, age=mi.Int32(0), ox=pix.px, oy=pix.py)
    return Reservoir.where(active, out, r)


def evaluate_targets(cands: list[Reservoir], member: list, domains: list, mis: str):
    """TargetMatrix: p[i][k] = p_hat_k(y_i), candidate i's sample at candidate k's surface and
    emitters (only the entries the MIS mode reads)."""
    n = len(cands)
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


def spatial_needs_ray(params: dict, r: Reservoir, pix: Pixels, u_schedule):
    """The spatial pass's ray schedule (`rays`): always, a random fraction, or by age/distance."""
    rule = params["rays"]
    if rule == "spatial":
        return mi.Bool(True)
    if rule == "fraction":
        return u_schedule < float(np.float32(params["spatial_fraction"]))
    dx, dy = r.ox - pix.px, r.oy - pix.py
    reusable = (
        (r.age > 0)
        & (r.age <= int(params["max_age"]))
        & (dr.sqrt(dx * dx + dy * dy) < float(np.float32(params["max_distance"])))
    )
    return ~reusable


# --- one function per pass ----------------------------------------------------------------------


def sample_initial(S: GBuffer, E: EmitterTable, m_init: int, rng: Rng) -> Reservoir:
    """sampleInitial over all pixels: m_init candidates by the alias table, resampled by p_hat
    (risCandidate, risW); M = 1."""
    N = dr.width(S.valid)
    w_sum = mi.Float(0)
    sel_e, sel_u, sel_v, sel_p = dr.full(mi.Int32, -1, N), mi.Float(0), mi.Float(0), mi.Float(0)
    for _ in range(m_init):
        u0, u1, u2, us = rng.next(), rng.next(), rng.next(), rng.next()
        e, u, v = E.sample_at(S.position, u0, u1, u2)
        pdf = E.source_pdf_at(S.position, e, u, v)
        p_hat = E.evaluate(S, e, u, v).p_hat
        w_sum, take = ris_candidate(w_sum, p_hat, pdf, m_init, us, e >= 0)
        sel_e, sel_u, sel_v, sel_p = (
            dr.select(take, e, sel_e),
            dr.select(take, u, sel_u),
            dr.select(take, v, sel_v),
            dr.select(take, p_hat, sel_p),
        )
    z = dr.zeros(mi.Float, N)
    Wr = ris_W(w_sum, sel_p)
    canonical = Reservoir(
        sel_e,
        sel_u,
        sel_v,
        Wr,
        dr.full(mi.Float, 1.0, N),
        z,
        V3(z, z, z),
        dr.zeros(mi.Int32, N),
        dr.full(mi.Float, -1.0, N),
        dr.full(mi.Float, -1.0, N),
    )
    canonical = canonical.clear_sample(~((Wr > 0) & dr.isfinite(Wr)))
    return Reservoir.where(S.valid, canonical, Reservoir.empty_of(N))


def initial_pass(st: FrameState, params: dict, switches: MethodSwitches, seed: int) -> PassResult:
    """The initial pass: sample_initial, then the initial shadow ray and bitterli2020's discard."""
    S = st.gbuffer
    tracer = Tracer()
    rng = Rng(seed, st.frame, st.pixels.index, "initial")
    canonical = sample_initial(S, st.emitters, int(params["m_init"]), rng)
    if switches.initial_visibility:
        canonical = trace_visibility(tracer, st, canonical, S.valid & ~canonical.empty())
        if switches.discard_invisible_initial:
            canonical = canonical.clear_sample(S.valid & (canonical.vbar == 0))
    return PassResult(canonical.evaluated(), tracer.rays)


def temporal_pass(
    st: FrameState,
    prev: PreviousFrame | None,
    stored: Reservoir,
    canonical: Reservoir,
    scene: Scene,
    params: dict,
    switches: MethodSwitches,
    seed: int,
) -> PassResult:
    """Temporal reuse: the stored reservoir at the reprojected pixel (object motion through the
    previous transform, the previous camera), the same-mesh/normal/depth test, m_cap and age,
    combined with the canonical one over the previous frame's surface and emitters."""
    if prev is None or not int(params["temporal"]):
        return PassResult(canonical.evaluated())
    S, pix = st.gbuffer, st.pixels
    W, H = scene.resolution
    sf_prev = max(0, min(st.frame - 1, scene.frames - 1))
    safe_mesh = mi.UInt32(dr.maximum(S.mesh, 0))
    xf = padded(np.stack([m.to_world[sf_prev] for m in scene.meshes]) if scene.meshes else np.eye(4)[None])
    rows = [[dr.gather(mi.Float64, mi.Float64(xf[:, r, c]), safe_mesh, S.valid) for c in range(4)] for r in range(3)]
    x_prev = affine_point_gathered(rows, S.local_position)
    ok, ppx, ppy, depth = prev.geometry.camera.project(x_prev)
    qx, qy = mi.Int32(dr.floor(ppx)), mi.Int32(dr.floor(ppy))
    ok &= S.valid & (qx >= 0) & (qy >= 0) & (qx < W) & (qy < H)
    q = mi.UInt32(dr.select(ok, qy * W + qx, 0))
    ps = prev.gbuffer.gather(q, ok)
    nt, dt = float(np.float32(params["normal_threshold"])), float(np.float32(params["depth_threshold"]))
    ok &= (
        ps.valid
        & (ps.mesh == S.mesh)
        & (dot(ps.normal, S.normal) >= nt)
        & ~(dr.abs(depth - ps.view_depth) > dt * ps.view_depth)
    )
    t = stored.gather(q, ok)
    ok &= t.finite()
    t = t.replace(
        M=dr.minimum(t.M, float(params["m_cap"]) * dr.maximum(canonical.M, 1.0)),
        age=t.age + 1,
        ox=t.ox + mi.Float(pix.x - qx),
        oy=t.oy + mi.Float(pix.y - qy),
    )
    rng = Rng(seed, st.frame, pix.index, "temporal")
    u_select = [rng.next(), rng.next()]
    cands, member = [canonical, t], [mi.Bool(True), ok]
    p = evaluate_targets(cands, member, [(S, st.emitters), (ps, prev.emitters)], params["mis"])
    combined = combine(cands, member, p, u_select, params["mis"], switches.combine == "wis")
    return PassResult(Reservoir.where(ok, combined, canonical).evaluated())


def spatial_pass(st: FrameState, temporal: Reservoir, params: dict, switches: MethodSwitches, seed: int) -> PassResult:
    """Spatial reuse: spatial_k neighbours in a disk of spatial_radius (std::lround offsets),
    the normal/depth test, the schedule's shadow rays, then one combine over the set."""
    K = int(params["spatial_k"])
    if K <= 0:
        return PassResult(temporal.evaluated())
    S, E, pix = st.gbuffer, st.emitters, st.pixels
    W, H = st.geometry.camera.W, st.geometry.camera.H
    tracer = Tracer()
    rng = Rng(seed, st.frame, pix.index, "spatial")
    schedule = Rng(seed, st.frame, pix.index, "schedule")
    radius_px = float(np.float32(params["spatial_radius"]))
    nt, dt = float(np.float32(params["normal_threshold"])), float(np.float32(params["depth_threshold"]))
    cands, member, domains = [temporal], [mi.Bool(True)], [(S, E)]
    for _ in range(K):
        radius = radius_px * dr.sqrt(rng.next())
        phi = TWO_PI * rng.next()
        u_schedule = schedule.next()
        nx, ny = pix.x + lround(radius * dr.cos(phi)), pix.y + lround(radius * dr.sin(phi))
        ok = S.valid & ~((nx == pix.x) & (ny == pix.y)) & (nx >= 0) & (ny >= 0) & (nx < W) & (ny < H)
        nidx = mi.UInt32(dr.select(ok, ny * W + nx, 0))
        ns = S.gather(nidx, ok)
        ok &= similar(S, ns, nt, dt)
        r = temporal.gather(nidx, ok)
        if switches.combine is not None:
            need = spatial_needs_ray(params, r, pix, u_schedule)
            r = trace_visibility(tracer, st, r, ok & ~r.empty() & need)
        cands.append(r.evaluated())
        member.append(ok)
        domains.append((ns, E))
    # uSelect: one draw per member, in set order (per-lane counters past the 2K draws)
    counter = mi.UInt32(2 * K)
    u_select = []
    for i in range(len(cands)):
        rng.index = counter
        u_select.append(rng.next())
        counter = dr.select(member[i], counter + 1, counter)
    p = evaluate_targets(cands, member, domains, params["mis"])
    combined = combine(cands, member, p, u_select, params["mis"], switches.combine == "wis")
    neighbours = mi.Int32(0)
    for i in range(1, len(cands)):
        neighbours += dr.select(member[i], 1, 0)
    spatial = Reservoir.where(S.valid & (neighbours > 0), combined, temporal)
    return PassResult(spatial.evaluated(), tracer.rays)


def shade_pass(st: FrameState, r: Reservoir, switches: MethodSwitches):
    """Shade: emission + f(y) W times the visibility of the method (the final shadow ray, the
    carried vbar, or the carried RGB C). Returns (colour, the stored reservoirs, rays)."""
    S = st.gbuffer
    tracer = Tracer()
    has = S.valid & ~r.empty()
    c = st.emitters.evaluate(S, r.e, r.u, r.v, has)
    if switches.trace_final:
        r = trace_visibility(tracer, st, r, has)
        add = scale(c.f, r.W * r.vbar)
    elif switches.carry_rgb:
        add = scale(r.C, c.p_hat * r.W)
    else:
        add = scale(c.f, r.W * r.vbar)
    color = S.emission + select3(has, add, V3(0, 0, 0))
    r.evaluated()
    dr.eval(color)
    return color, r, tracer.rays


# --- the frame loop ------------------------------------------------------------------------------


class PassTimes:
    """ms per pass in the order they ran (pass_timer.h): `with times("initial"): ...`. Dr.Jit's
    LLVM backend runs an evaluated kernel asynchronously on its thread pool, so each pass waits
    for its kernels before its clock stops: unsynchronised, a pass's work was booked to the
    next pass that read back a result, and the shade pass's to the image read-back after the
    frame's timings (~9 of a 320x180 petit_coin frame's ~50 ms, bench/README.md session 8)."""

    def __init__(self):
        self.ms: dict[str, float] = {}

    @contextmanager
    def __call__(self, name: str):
        t0 = time.perf_counter()
        yield
        dr.sync_thread()
        self.ms[name] = self.ms.get(name, 0.0) + (time.perf_counter() - t0) * 1e3


class SceneResources:
    """What the frames of every job of one scene share (render_many): its geometry scene (an
    Embree BVH) and its emitter tables. A static scene keeps its one geometry scene for every
    job. An animated one keeps only the current frame's: the G-buffer's kernels compare hit
    shapes with the meshes' pointers, literals of the kernel, so several live frame scenes
    (distinct pointers) would each compile their own kernels, where rebuilding one scene at a
    time reuses its freed addresses and the compiled kernels (measured: keeping every frame of
    moving_occluder cost ~200 ms a frame of compilation)."""

    def __init__(self, scene: Scene):
        self.scene = scene
        self.animated = any(m.animated for m in scene.meshes)
        self.geometry_cache: dict = {}
        self.emitters = EmitterCache(scene, scene.vpl.clamp if scene.vpl else 10.0)

    def geometry(self, sf: int):
        key = sf if self.animated else 0
        if key not in self.geometry_cache:
            self.geometry_cache.clear()
            self.geometry_cache[key] = geometry_scene(self.scene, sf)
        return self.geometry_cache[key]


class FrameLoop:
    """renderSequence for the methods (the reference is reference.py): per frame the passes
    bvh, emitters, [vpl], gbuffer, initial, temporal, spatial, shade, each timed under that name
    as the native backends do (Embree times its VPLs inside `emitters`, Vulkan and this backend
    as `vpl`)."""

    def __init__(self, scene: Scene, method: str, params: dict, seed: int, resources: SceneResources | None = None):
        self.scene, self.method, self.params, self.seed = scene, method, params, int(seed)
        self.switches = METHOD_SWITCHES[method]
        self.W, self.H = scene.resolution
        self.stored = Reservoir.empty_of(self.W * self.H)
        self.prev: PreviousFrame | None = None
        self.resources = resources if resources is not None else SceneResources(scene)
        self.light_path_rays = 0  # instant radiosity paths of the last frame (not shadow rays)
        self.raw_ray_baseline = False
        self.raw_ray_ms = None  # the last frame's bare shadow rays, with raw_ray_baseline

    def frame_state(self, f: int, times: PassTimes) -> FrameState:
        """bvh, emitters, vpl and gbuffer: what the resampling passes read."""
        scene = self.scene
        sf = min(f, scene.frames - 1)
        with times("bvh"):
            fr = Frame(scene, sf, self.resources.geometry(sf))
        with times("emitters"):
            E = self.resources.emitters.table(sf)
        self.light_path_rays = 0
        if scene.vpl is not None:
            with times("vpl"):
                E, self.light_path_rays = self.resources.emitters.with_vpls(sf, E, (fr.geometry, fr.shapes))
        pixels = Pixels.of(self.W, self.H)
        with times("gbuffer"):
            S = gbuffer(scene, fr)
            if E.domes:  # a camera ray that misses sees the domes (gbuffer.cpp addBackground)
                d = fr.camera.direction(pixels.px + 0.5, pixels.py + 0.5)
                S.emission = select3(S.valid, S.emission, E.background(d))
        return FrameState(f, sf, fr, S, E, pixels)

    def render_frame(self, f: int):
        times = PassTimes()
        st = self.frame_state(f, times)
        P, sw, seed = self.params, self.switches, self.seed
        with times("initial"):
            initial = initial_pass(st, P, sw, seed)
        with times("temporal"):
            temporal = temporal_pass(st, self.prev, self.stored, initial.reservoirs, self.scene, P, sw, seed)
        with times("spatial"):
            spatial = spatial_pass(st, temporal.reservoirs, P, sw, seed)
        with times("shade"):
            color, final, final_rays = shade_pass(st, spatial.reservoirs, sw)
        rays = {"initial": initial.rays, "spatial": spatial.rays, "final": final_rays}
        self.raw_ray_ms = raw_ray_baseline(st, int(sum(rays.values())), seed) if self.raw_ray_baseline else None
        self.stored = final
        self.prev = PreviousFrame(st.geometry, st.gbuffer, st.emitters)
        H, W = self.H, self.W
        albedo, normal = aux_images(st.gbuffer, W, H)
        img = {
            "rgb": np.stack([color.x.numpy(), color.y.numpy(), color.z.numpy()], -1).reshape(H, W, 3),
            "vbar": final.vbar.numpy().reshape(H, W),
            "W": final.W.numpy().reshape(H, W),
            "M": final.M.numpy().reshape(H, W),
            "albedo": albedo,
            "normal": normal,
        }
        return img, times.ms, rays


def aux_images(S: GBuffer, W: int, H: int) -> tuple[np.ndarray, np.ndarray]:
    """The G-buffer's albedo and normal as (H, W, 3) images: the frame's denoiser aux channels
    (0 where the camera ray misses: gbuffer() zeroes them there, as Embree's writeAuxImages)."""
    planes = lambda v: np.stack([v.x.numpy(), v.y.numpy(), v.z.numpy()], -1).reshape(H, W, 3).astype(np.float32)  # noqa: E731
    return planes(S.albedo), planes(S.normal)


def primary_aux(scene: Scene, sf: int) -> tuple[np.ndarray, np.ndarray]:
    """(albedo, normal) of scene frame sf's primary hits, for a frame rendered without a
    G-buffer of this module (the reference)."""
    W, H = scene.resolution
    return aux_images(gbuffer(scene, Frame(scene, sf)), W, H)


def raw_ray_baseline(st: FrameState, count: int, seed: int) -> float:
    """ms of `count` bare shadow rays on the frame's geometry scene (`--raw-ray-baseline`), as
    frame_loop.cpp's rawRayBaseline builds them: ray j from valid pixel j mod (valid pixels) to a
    light point drawn from stream RawBench, traced one ray at a time as the frame's are. Only the
    ray_test kernels are timed (the rays are built and evaluated first): the ray-tracing limit of
    the frame's shadow rays."""
    S, E = st.gbuffer, st.emitters
    valid = np.flatnonzero(S.valid.numpy())
    if count <= 0 or len(valid) == 0 or not E.usable:
        return 0.0
    j = dr.arange(mi.UInt32, count)
    pixel = dr.gather(mi.UInt32, mi.UInt32(valid.astype(np.uint32)), j % dr.opaque(mi.UInt32, len(valid)))
    s = S.gather(pixel, mi.Bool(True))
    rng = Rng(seed, st.frame, j, "rawbench")
    u0, u1, u2 = rng.next(), rng.next(), rng.next()
    e, u, v = E.sample(u0, u1, u2)
    c = E.evaluate(s, e, u, v)
    lit = c.p_hat > 0
    to_light = select3(lit, c.to_light, s.normal)
    distance = dr.select(lit, c.distance, 1.0)
    eps = 1e-5 * (1.0 + max_abs(s.position))
    o = s.position + scale(s.normal, eps)
    finite = dr.isfinite(distance)
    end = s.position + scale(to_light, dr.select(finite, distance, 0.0))
    tfar = dr.select(finite, distance - eps - 1e-5 * (1.0 + max_abs(end)), dr.inf)
    ray = mi.Ray3f(mi.Point3f(o), mi.Vector3f(to_light))
    ray.maxt = dr.select(tfar > 0, tfar, 1.0)
    dr.eval(ray.o, ray.d, ray.maxt)
    dr.sync_thread()  # the rays built before the clock starts (evaluation is asynchronous)
    t0 = time.perf_counter()
    occluded = occluded_one_ray_at_a_time(st.geometry.geometry, ray, mi.Bool(True))  # as the frame traces
    dr.eval(occluded)
    dr.sync_thread()
    return (time.perf_counter() - t0) * 1e3
