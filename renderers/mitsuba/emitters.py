"""The emitter records of core/emitters.py as Dr.Jit arrays: the alias table (Vose, built
exactly as renderers/native_common/emitters.cpp), point sampling per docs/interchange.md, the
source pdf, and the unshadowed contribution f_q(y) with its target p_hat = luminance(f)."""

from __future__ import annotations

import numpy as np

from .albedo import AlbedoTables, texture_lookup
from .env import load
from .vec import HALF_PI, INV_PI, QUARTER_PI, TWO_PI, V3, dot, luminance, normalize, scale, select3

mi, dr, _variant, _ = load()

RECT, DISK, SPHERE, DISTANT, POINT, TRIANGLE, VPL, DOME = range(8)
FLOATS = 32  # core/emitters.py EMITTER_FLOATS


def alias_table(power: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """(prob float32, alias int32, total power float32), Vose's method in the C++ order."""
    n = len(power)
    prob = np.zeros(n, dtype=np.float32)
    alias = np.zeros(n, dtype=np.int32)
    p = np.maximum(power.astype(np.float32), np.float32(0)).astype(np.float64)
    acc = 0.0  # the C++ sums doubles in order
    for x in p.tolist():
        acc += x
    total = acc
    total_f = float(np.float32(acc))
    if n == 0 or total <= 0:
        return prob, alias, total_f
    scaled = (p * float(n) / total).tolist()
    small = [i for i in range(n) if scaled[i] < 1.0]
    large = [i for i in range(n) if scaled[i] >= 1.0]
    while small and large:
        s, l = small[-1], large[-1]
        small.pop()
        prob[s] = np.float32(scaled[s])
        alias[s] = l
        scaled[l] = (scaled[l] + scaled[s]) - 1.0
        if scaled[l] < 1.0:
            large.pop()
            small.append(l)
    for i in large:
        prob[i], alias[i] = 1.0, i
    for i in small:
        prob[i], alias[i] = 1.0, i
    return prob, alias, total_f


def concentric_disk(u, v):
    a, b = 2.0 * u - 1.0, 2.0 * v - 1.0
    first = dr.abs(a) > dr.abs(b)
    r = dr.select(first, a, b)
    phi = dr.select(first, QUARTER_PI * (b / a), HALF_PI - QUARTER_PI * (a / b))
    zero = (a == 0) & (b == 0)
    return dr.select(zero, 0.0, r * dr.cos(phi)), dr.select(zero, 0.0, r * dr.sin(phi))


def orthonormal_basis(n):
    sign = dr.select(n.z >= 0, 1.0, -1.0)  # copysign(1, n.z) (a -0 z is not expected)
    a = -1.0 / (sign + n.z)
    c = n.x * n.y * a
    t = V3(1.0 + sign * n.x * n.x * a, sign * c, -sign * n.x)
    b = V3(c, sign + n.y * n.y * a, -n.y)
    return t, b


def sample_cone(axis, cos_max, u, v):
    cos_t = 1.0 - u * (1.0 - cos_max)
    sin_t = dr.sqrt(dr.maximum(0.0, 1.0 - cos_t * cos_t))
    phi = TWO_PI * v
    t, b = orthonormal_basis(axis)
    x = scale(t, sin_t * dr.cos(phi))
    y = scale(b, sin_t * dr.sin(phi))
    return normalize(x + y + scale(axis, cos_t))


def sphere_cone(centre, radius, x):
    """(inside-or-degenerate mask, unit axis from the centre towards x, sin^2 and 1 - cos of the
    cone's half-angle): emitters.cpp sphereCone; the mask marks where the whole area is sampled."""
    w = x - centre
    dc2 = dot(w, w)
    r2 = radius * radius
    whole = ~(radius > 0) | ~(dc2 > r2)
    sin2 = r2 / dr.select(whole, 1.0, dc2)
    one_minus_cos = sin2 / (1.0 + dr.sqrt(dr.maximum(0.0, 1.0 - sin2)))  # no cancellation in a small cone
    axis = scale(w, 1.0 / dr.sqrt(dr.select(whole, 1.0, dc2)))
    return whole, axis, sin2, one_minus_cos


def sample_visible_sphere(axis, sin2_max, one_minus_cos_max, u1, u2):
    """The sphere coordinates (u, v) of the point (u1, u2) draw uniformly in the cone:
    emitters.cpp sampleVisibleSphere (pbrt-v4's Sphere::Sample)."""
    t = u1 * one_minus_cos_max  # 1 - cos(theta), theta from the cone's axis at x
    sin2_theta, cos_theta = t * (2.0 - t), 1.0 - t
    safe = dr.select(sin2_max > 0, sin2_max, 1.0)
    cos_alpha = sin2_theta / dr.sqrt(safe) + cos_theta * dr.sqrt(dr.maximum(0.0, 1.0 - sin2_theta / safe))
    sin_alpha = dr.sqrt(dr.maximum(0.0, 1.0 - cos_alpha * cos_alpha))
    phi = TWO_PI * u2
    t0, t1 = orthonormal_basis(axis)
    n = scale(axis, cos_alpha) + scale(scale(t0, dr.cos(phi)) + scale(t1, dr.sin(phi)), sin_alpha)
    v = dr.atan2(n.y, n.x) / TWO_PI
    v = dr.select(v < 0, v + 1.0, v)
    v = dr.select(v >= 1.0, 0.0, v)
    return dr.clip(0.5 * (1.0 - n.z), 0.0, 1.0), v


def smoothstep01(t):
    t = dr.clip(t, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def shaping_factor(axis, cutoff, start, focus, tint, shaped, emit_dir):
    """The ShapingAPI factor (RGB) for unit emission directions: emitters.cpp shapingFactor."""
    cos_t = dr.clip(dot(axis, emit_dir), -1.0, 1.0)
    theta = dr.acos(cos_t)
    span = dr.select(start < cutoff, cutoff - start, 1.0)
    cone = dr.select(start < cutoff, 1.0 - smoothstep01((theta - start) / span), 1.0)
    cone = dr.select(theta > cutoff, 0.0, cone)
    falloff = dr.select(focus > 0, dr.power(dr.abs(cos_t), focus), 1.0)

    def k(t):
        return (t + (1.0 - t) * falloff) * cone

    f = V3(k(tint.x), k(tint.y), k(tint.z))
    return select3(shaped, f, V3(1.0, 1.0, 1.0))


def scene_textures(scene) -> list:
    """The scene's textures as EmitterTable takes them."""
    return [(t.pixels, t.wrap_s, t.wrap_t) for t in scene.textures]


def scene_link_masks(scene) -> np.ndarray:
    """Each of the scene's meshes' light-link mask (core/light_links.py), as EmitterTable takes
    them: Surface.mesh indexes them."""
    from core.light_links import light_groups, mesh_mask

    groups = light_groups(scene)
    return np.array([mesh_mask(scene, m, groups) for m in scene.meshes], dtype=np.uint32)


class Contribution:
    """f (RGB), p_hat, unit direction to the light and distance (inf for distant lights)."""

    def __init__(self, f, p_hat, to_light, distance):
        self.f, self.p_hat, self.to_light, self.distance = f, p_hat, to_light, distance


class EmitterTable:
    """One frame's emitters (the (L, 32) float32 records) on the device, with the dome texels
    (core/environment.py environment_table) when the scene has textured domes."""

    def __init__(
        self,
        records: np.ndarray,
        vpl_clamp: float = 10.0,
        texels: np.ndarray | None = None,
        alias_arrays=None,
        textures: list | None = None,
        link_masks: np.ndarray | None = None,
    ):
        """alias_arrays: alias_table() of these records' powers, when the caller has it;
        textures: (pixels, wrap_s, wrap_t) of the scene's textures (scene_textures), which
        textured emitter triangles look their radiance up in; link_masks: the meshes' light-link
        masks (scene_link_masks), which records of linked lights need."""
        records = np.asarray(records, dtype=np.float32).reshape(-1, FLOATS)
        self.emission_textures = None
        if np.any((records[:, 0] == TRIANGLE) & (records[:, 31] != 0)):
            if textures is None:
                raise ValueError("textured emitter records need the scene's textures (EmitterTable textures=)")
            self.emission_textures = AlbedoTables.build([], textures)
        self.records = records
        self.count = len(records)
        lights = (records[:, 0] != TRIANGLE) & (records[:, 0] != VPL)
        groups = np.where(lights, records[:, 30], 0).astype(np.int32)
        self.linked = bool(np.any(groups > 0))
        if self.linked and link_masks is None:
            raise ValueError("records of linked lights need the meshes' link masks (EmitterTable link_masks=)")
        self.vpl_clamp = float(np.float32(vpl_clamp))
        if alias_arrays is None:
            alias_arrays = alias_table(records[:, 18]) if self.count else (np.zeros(0), np.zeros(0), 0.0)
        self.alias_arrays = alias_arrays
        prob, alias, total = alias_arrays
        self.total_power = total
        self.usable = self.count > 0 and total > 0
        # One padding row: a width-1 array would become a JIT literal baked into the kernels (a
        # recompile for every new table); padded, the tables are memory and kernels are reused.
        self.domes = [int(i) for i in np.nonzero(records[:, 0] == DOME)[0]]
        records = np.concatenate([records, np.zeros((1, FLOATS), dtype=np.float32)])
        prob = np.concatenate([np.asarray(prob, np.float32), np.ones(1, np.float32)])
        alias = np.concatenate([np.asarray(alias, np.int32), np.zeros(1, np.int32)])

        def col(j):
            return mi.Float(records[:, j])

        def vec(j):
            return mi.Vector3f(col(j), col(j + 1), col(j + 2))

        self.type = mi.Int32(records[:, 0].astype(np.int32))
        self.p, self.a, self.b, self.n, self.radiance = vec(1), vec(4), vec(7), vec(10), vec(13)
        self.param, self.measure, self.power = col(16), col(17), col(18)
        self.axis, self.cutoff, self.start, self.focus = vec(20), col(23), col(24), col(25)
        self.tint, self.shaped = vec(26), mi.Bool(records[:, 29] != 0)
        self.uv = [col(20 + k) for k in range(6)]  # a textured triangle's corner uvs
        self.tex_index, self.textured = mi.Int32(records[:, 30].astype(np.int32)), mi.Bool(records[:, 31] != 0)
        self.link_group = mi.Int32(np.concatenate([groups, np.zeros(1, np.int32)]))
        masks = np.zeros(0, np.uint32) if link_masks is None else np.asarray(link_masks, np.uint32)
        self.link_masks = mi.UInt32(np.concatenate([masks, np.zeros(1, np.uint32)]))
        tex = np.zeros((1, 8), np.float32) if texels is None or len(texels) == 0 else np.asarray(texels, np.float32)
        tex = np.concatenate([tex, np.zeros((1, 8), np.float32)])  # padding (see above)
        self.tex_rgb = mi.Vector3f(mi.Float(tex[:, 0]), mi.Float(tex[:, 1]), mi.Float(tex[:, 2]))
        self.tex_pdf, self.tex_prob, self.tex_alias = (
            mi.Float(tex[:, 3]),
            mi.Float(tex[:, 4]),
            mi.Int32(tex[:, 5].astype(np.int32)),
        )
        self.alias_prob = mi.Float(prob.astype(np.float32))
        self.alias = mi.Int32(alias.astype(np.int32))
        # opaque scalars: kernels do not change (and recompile) with the emitter count or power
        self._count_f = dr.opaque(mi.Float, float(self.count))
        self._count_m1 = dr.opaque(mi.Int32, self.count - 1)
        self._total = dr.opaque(mi.Float, float(self.total_power) if self.usable else 1.0)

    def lights_surface(self, surface, e, active):
        """Light linking: a linked light (group g) lights the meshes whose mask has bit g - 1."""
        group = self._g(self.link_group, e, active)
        mask = dr.gather(mi.UInt32, self.link_masks, mi.UInt32(dr.maximum(surface.mesh, 0)), active)
        bit = (mask >> mi.UInt32(dr.maximum(group - 1, 0))) & 1
        return (group == 0) | ((bit != 0) & (surface.mesh >= 0))

    # --- gathers -----------------------------------------------------------------------------
    def _g(self, arr, e, active):
        idx = mi.UInt32(dr.maximum(e, 0))
        return dr.gather(type(arr), arr, idx, active)

    def sample(self, u0, u1, u2):
        """(emitter Int32, -1 when there is nothing to pick; u; v)."""
        if not self.usable:
            return dr.full(mi.Int32, -1, dr.width(u0)), u1, u2
        scaled = u0 * self._count_f
        i = dr.minimum(mi.Int32(scaled), self._count_m1)
        frac = scaled - mi.Float(i)
        prob = dr.gather(mi.Float, self.alias_prob, mi.UInt32(i))
        alias = dr.gather(mi.Int32, self.alias, mi.UInt32(i))
        return dr.select(frac < prob, i, alias), u1, u2

    def source_pdf(self, e, u=None, v=None):
        if not self.usable:
            return dr.zeros(mi.Float, dr.width(e))
        active = e >= 0
        t = self._g(self.type, e, active)
        power, measure = self._g(self.power, e, active), self._g(self.measure, e, active)
        pick = dr.maximum(0.0, power) / self._total
        area = (t == RECT) | (t == DISK) | (t == SPHERE) | (t == TRIANGLE)
        pdf = dr.select(
            area,
            dr.select(measure > 0, pick / measure, 0.0),
            dr.select(t == DISTANT, dr.select(measure > 0, pick / measure, pick), pick),
        )
        if u is not None and self.domes:
            _, _, dome_pdf = self.dome_direction(e, u, v, active & (t == DOME))
            pdf = dr.select(t == DOME, pick * dome_pdf, pdf)
        return dr.select(active, pdf, 0.0)

    def sample_at(self, x, u0, u1, u2):
        """sample's emitter, then a sphere light's point drawn in the cone it subtends at the
        shading points x, its sphere coordinates as (u, v) (EmitterSet::sampleAt)."""
        e, u, v = self.sample(u0, u1, u2)
        if not self.usable:
            return e, u, v
        active = e >= 0
        sphere = active & (self._g(self.type, e, active) == SPHERE)
        whole, axis, sin2, one_minus_cos = sphere_cone(self._g(self.p, e, sphere), self._g(self.param, e, sphere), x)
        cone = sphere & ~whole
        su, sv = sample_visible_sphere(axis, dr.select(cone, sin2, 0.0), one_minus_cos, u, v)
        return e, dr.select(cone, su, u), dr.select(cone, sv, v)

    def sphere_point_pdf(self, e, x, q, active):
        """The area pdf of points q on sphere lights e drawn from x, no pick (spherePointPdf)."""
        centre, radius = self._g(self.p, e, active), self._g(self.param, e, active)
        measure = self._g(self.measure, e, active)
        whole, _, _, one_minus_cos = sphere_cone(centre, radius, x)
        w = q - x
        d2 = dot(w, w)
        inv_d = 1.0 / dr.sqrt(dr.select(d2 > 0, d2, 1.0))
        cos_y = dr.maximum(0.0, -dot(normalize(q - centre), scale(w, inv_d)))
        cone = dr.select(d2 > 0, cos_y / (d2 * (TWO_PI * one_minus_cos)), 0.0)
        pdf = dr.select(whole, 1.0 / dr.select(measure > 0, measure, 1.0), cone)
        return dr.select(measure > 0, pdf, 0.0)

    def source_pdf_at(self, x, e, u, v):
        """source_pdf of the samples sample_at draws at x (EmitterSet::sourcePdfAt)."""
        pdf = self.source_pdf(e, u, v)
        if not self.usable:
            return pdf
        active = e >= 0
        sphere = active & (self._g(self.type, e, active) == SPHERE)
        q, _, _ = self.point_on(e, u, v, sphere)
        pick = dr.maximum(0.0, self._g(self.power, e, sphere)) / self._total
        return dr.select(sphere, pick * self.sphere_point_pdf(e, x, q, sphere), pdf)

    def dome_direction(self, e, u, v, active):
        """(direction, radiance, solid-angle pdf) of dome samples: emitters.cpp domeDirection."""
        p, rad = self._g(self.p, e, active), self._g(self.radiance, e, active)
        a, b, n = self._g(self.a, e, active), self._g(self.b, e, active), self._g(self.n, e, active)
        off, W, H = mi.Int32(p.x), mi.Int32(p.y), mi.Int32(p.z)
        textured = active & (W > 0)
        count = dr.maximum(W * H, 1)
        scaled = u * mi.Float(count)
        i = dr.minimum(mi.Int32(scaled), count - 1)
        frac = scaled - mi.Float(i)
        prob = dr.gather(mi.Float, self.tex_prob, mi.UInt32(dr.maximum(off + i, 0)), textured)
        take = frac < prob
        texel = dr.select(take, i, dr.gather(mi.Int32, self.tex_alias, mi.UInt32(dr.maximum(off + i, 0)), textured))
        s = dr.select(take, frac / dr.select(prob > 0, prob, 1.0), (frac - prob) / dr.select(prob < 1, 1.0 - prob, 1.0))
        s = dr.minimum(s, 0.99999994)
        at = mi.UInt32(dr.maximum(off + texel, 0))
        Wm, Hf = dr.maximum(W, 1), mi.Float(dr.maximum(H, 1))
        row = texel // Wm
        col = texel - row * Wm
        x = (mi.Float(col) + s) / mi.Float(Wm)
        c0, c1 = dr.cos(dr.pi * mi.Float(row) / Hf), dr.cos(dr.pi * mi.Float(row + 1) / Hf)
        cos_t = c0 + v * (c1 - c0)
        sin_t = dr.sqrt(dr.maximum(0.0, 1.0 - cos_t * cos_t))
        lon = dr.pi * (1.0 - 2.0 * x)
        tex_local = V3(sin_t * dr.sin(lon), cos_t, sin_t * dr.cos(lon))
        z = 1.0 - 2.0 * u
        r = dr.sqrt(dr.maximum(0.0, 1.0 - z * z))
        phi = TWO_PI * v
        const_local = V3(r * dr.cos(phi), r * dr.sin(phi), z)
        local = select3(textured, tex_local, const_local)
        d = normalize(scale(a, local.x) + scale(b, local.y) + scale(n, local.z))
        texel_rgb = dr.gather(mi.Vector3f, self.tex_rgb, at, textured)
        radiance = select3(textured, V3(rad.x * texel_rgb.x, rad.y * texel_rgb.y, rad.z * texel_rgb.z), rad)
        pdf = dr.select(textured, dr.gather(mi.Float, self.tex_pdf, at, textured), 1.0 / (4.0 * dr.pi))
        return d, radiance, pdf

    def dome_radiance(self, j: int, d):
        """Radiance of dome record j seen along world directions d (nearest texel)."""
        rec = self.records[j]
        a, b, n, L = rec[4:7], rec[7:10], rec[10:13], rec[13:16]
        off, W, H = int(rec[1]), int(rec[2]), int(rec[3])
        if W == 0:
            one = dr.full(mi.Float, 1.0, dr.width(d.x))
            return V3(one * float(L[0]), one * float(L[1]), one * float(L[2]))
        lx = d.x * float(a[0]) + d.y * float(a[1]) + d.z * float(a[2])
        ly = d.x * float(b[0]) + d.y * float(b[1]) + d.z * float(b[2])
        lz = d.x * float(n[0]) + d.y * float(n[1]) + d.z * float(n[2])
        x = 0.5 - dr.atan2(lx, lz) / TWO_PI
        col = dr.clip(mi.Int32(x * float(W)), 0, W - 1)
        theta = dr.acos(dr.clip(ly, -1.0, 1.0))
        row = dr.clip(mi.Int32(theta / dr.pi * float(H)), 0, H - 1)
        rgb = dr.gather(mi.Vector3f, self.tex_rgb, mi.UInt32(off + row * W + col))
        return V3(rgb.x * float(L[0]), rgb.y * float(L[1]), rgb.z * float(L[2]))

    def background(self, d):
        """Radiance seen along world directions d past the scene: the sum of the domes."""
        zero = dr.zeros(mi.Float, dr.width(d.x))
        total = V3(zero, zero, zero)
        for j in self.domes:
            total = total + self.dome_radiance(j, d)
        return total

    def radiance_at(self, e, u, v, active):
        """The emitted radiance at the points point_on(e, u, v) gives: a textured triangle's
        bilinear texture lookup at the uv of the point's barycentrics, else the record's."""
        radiance = self._g(self.radiance, e, active)
        if self.emission_textures is None:
            return radiance
        textured = active & self._g(self.textured, e, active) & (self._g(self.type, e, active) == TRIANGLE)
        su = dr.sqrt(u)
        b1, b2 = su * (1.0 - v), su * v
        b0 = 1.0 - b1 - b2
        q = [self._g(c, e, textured) for c in self.uv]
        tu, tv = q[0] * b0 + q[2] * b1 + q[4] * b2, q[1] * b0 + q[3] * b1 + q[5] * b2
        index = mi.UInt32(dr.maximum(self._g(self.tex_index, e, textured), 0))
        tex = texture_lookup(self.emission_textures, index, tu, tv, textured)
        return select3(textured, V3(radiance.x * tex.x, radiance.y * tex.y, radiance.z * tex.z), radiance)

    def point_on(self, e, u, v, active):
        t = self._g(self.type, e, active)
        p, a, b = self._g(self.p, e, active), self._g(self.a, e, active), self._g(self.b, e, active)
        param, measure = self._g(self.param, e, active), self._g(self.measure, e, active)
        rect = p + scale(a, u) + scale(b, v)
        dx, dy = concentric_disk(u, v)
        disk = p + scale(a, dx) + scale(b, dy)
        z = 1.0 - 2.0 * u
        r = dr.sqrt(dr.maximum(0.0, 1.0 - z * z))
        phi = TWO_PI * v
        sphere = p + scale(V3(r * dr.cos(phi), r * dr.sin(phi), z), param)
        su = dr.sqrt(u)
        tri = p + scale(a, su * (1.0 - v)) + scale(b, su * v)
        distant = select3(measure > 0, sample_cone(p, param, u, v), p)
        out = p
        for code, value in ((RECT, rect), (DISK, disk), (SPHERE, sphere), (TRIANGLE, tri), (DISTANT, distant)):
            out = select3(t == code, value, out)
        return out, t, p

    def evaluate(self, surface, e, u, v, active=True):
        """f_q(y) at `surface` (a passes.Surface) for samples (e, u, v); zero where invalid."""
        active = mi.Bool(active) & (e >= 0) & surface.valid
        brdf = scale(surface.albedo, INV_PI)
        q, t, centre = self.point_on(e, u, v, active)
        n_e = self._g(self.n, e, active)
        radiance = self.radiance_at(e, u, v, active)
        is_distant = t == DISTANT
        # distant: q is the unit direction to the light
        cos_d = dot(surface.normal, q)
        w = q - surface.position
        d2 = dot(w, w)
        d = dr.sqrt(d2)
        inv_d = 1.0 / d
        dirv = V3(w.x * inv_d, w.y * inv_d, w.z * inv_d)
        cos_x = dot(surface.normal, dirv)
        ny = normalize(q - centre)
        g_area = cos_x * dr.maximum(0.0, dot(n_e, -dirv)) / d2
        g_sphere = cos_x * dr.maximum(0.0, dot(ny, -dirv)) / d2
        g_point = cos_x / d2
        g_vpl = dr.minimum(cos_x * dr.maximum(0.0, dot(n_e, -dirv)) / d2, self.vpl_clamp)
        g = dr.select(t == POINT, g_point, dr.select(t == VPL, g_vpl, dr.select(t == SPHERE, g_sphere, g_area)))
        ok_local = (d2 > 0) & (cos_x > 0) & (g > 0)
        factor = dr.select(is_distant, cos_d, g)
        ok = active & dr.select(is_distant, cos_d > 0, ok_local)
        br = V3(brdf.x * radiance.x, brdf.y * radiance.y, brdf.z * radiance.z)
        f = scale(br, factor)
        axis, cutoff = self._g(self.axis, e, active), self._g(self.cutoff, e, active)
        start, focus = self._g(self.start, e, active), self._g(self.focus, e, active)
        tint, shaped = self._g(self.tint, e, active), self._g(self.shaped, e, active)
        sh = shaping_factor(axis, cutoff, start, focus, tint, shaped & ~is_distant, -dirv)
        f = V3(f.x * sh.x, f.y * sh.y, f.z * sh.z)
        if self.domes:
            is_dome = t == DOME
            dd, dl, _ = self.dome_direction(e, u, v, active & is_dome)
            cos_dome = dot(surface.normal, dd)
            fd = scale(V3(brdf.x * dl.x, brdf.y * dl.y, brdf.z * dl.z), cos_dome)
            f = select3(is_dome, fd, f)
            ok = dr.select(is_dome, active & (cos_dome > 0), ok)
            q = select3(is_dome, dd, q)
            is_distant = is_distant | is_dome
        p_hat = luminance(f)
        ok &= (p_hat > 0) & dr.isfinite(p_hat)
        if self.linked:
            ok &= self.lights_surface(surface, e, active)
        f = select3(ok, f, V3(0, 0, 0))
        p_hat = dr.select(ok, p_hat, 0.0)
        to_light = select3(is_distant, q, dirv)
        distance = dr.select(is_distant, dr.inf, d)
        return Contribution(f, p_hat, to_light, distance)
