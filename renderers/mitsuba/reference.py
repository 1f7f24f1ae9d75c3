"""`reference`: Mitsuba's own `direct` integrator (its emitter sampling: code this project did
not write), driven sample by sample through integrator.sample() on rays through the pixel
centres.

Why not mi.render on the sensor: UsdLux lights are not geometry in visreuse, while a Mitsuba area
light is a shape that the camera sees and that occludes. Two measures make the integrand exactly
the methods' one, direct light at the primary hit x_q of the pixel centre:
1. Camera: the primary hit is found in the geometry scene (meshes only) on the pixel-centre ray
   (pipeline/camera_rays.py, which the Mitsuba sensor reproduces at film position
   ((px + 0.5) / W, (py + 0.5) / H) to ~1e-7, tested; the rays used are computed in the other
   backends' float order so that edge and crack pixels hit the same surface); the integrator's
   ray then starts on that ray a hair before x_q (1e-4 of the hit distance), so a light shape
   between the camera and x_q is never hit, and the integrator shades x_q.
2. Shadows: with few lights (<= PER_LIGHT_MAX) each UsdLux light is rendered in a scene of its
   own (all meshes + that light; emissive meshes' emitters in one more scene) and the images
   summed (direct light is linear in the lights), so no light shape ever occludes another light
   (in one scene with every light, Mitsuba's emitter sampling would be unbiased, but the light
   shapes would shadow each other and be hit by BSDF samples). Lights without a shape (point,
   directional) share one scene: they cannot shadow or be hit. The job's spp are split across
   these lighting scenes in proportion to their power (`allocate`), at least 2 each so that every
   scene has a variance estimate: the frame costs spp samples a pixel, not spp per light.
   With more lights all share one scene: light shapes may then shadow each other (documented; the
   scene's tests bound the effect).
3. A light shape at x_q itself (touching or coplanar with the surface): the integrator would hit
   the light instead of x_q; those pixels get 0 from that light's scene (exact for a coplanar
   light, whose cos_y is 0 on its plane) and are counted in render.json ("light_conflicts").
Variance of the mean: scene g's n_g samples give its mean m_g and the variance of that mean,
(E[x^2] - E[x]^2) / (n_g - 1); the frame is the sum of the m_g (a stratified estimator: each
scene's share is estimated independently), so its variance is the sum of theirs."""

from __future__ import annotations

import numpy as np

from core.ir import Scene

from .env import load
from .own_reference import own_sampling_reference, shaped_lights
from .scene import cone_lights, geometry_scene, is_rigid, light_dict, lighting_scene

mi, dr, _variant, _ = load()

PER_LIGHT_MAX = 64
START_BEFORE_HIT = 1e-4  # of the hit distance
LANES = 1 << 20  # samples per kernel launch
# Emitter sampling only: in a lighting scene of area lights, Mitsuba's emitter sampling has a
# nonzero pdf on every visible point of them, so it is unbiased on its own (the MIS weight is 1
# with no BSDF samples); the BSDF sample's full ray_intersect and emitter lookup cost ~6x the
# emitter sample here and only lower the variance of large, close lights.
BSDF_SAMPLES = 0


def pixel_rays(scene: Scene, geometry, frame: int, use_sensor: bool = False):
    """The sensor's rays through the pixel centres and their primary hits in the geometry scene."""
    W, H = scene.resolution
    idx = dr.arange(mi.UInt32, W * H)
    if use_sensor and is_rigid(scene.camera.to_world[frame]):
        sensor = geometry.sensors()[0]
        pos = mi.Point2f((mi.Float(idx % W) + 0.5) / W, (mi.Float(idx // W) + 0.5) / H)
        ray, _ = sensor.sample_ray(0.0, 0.0, pos, mi.Point2f(0.5, 0.5))
    else:
        # The IR's formula (pipeline/camera_rays.py) in the float32 operation order of the other
        # backends: the same pixel-centre rays to the last bit, so that rays grazing an edge or a
        # crack between meshes hit the same surface. (The sensor's rays agree to ~1e-7 but a
        # different last bit can change the hit at an edge; an interpolated camera matrix with
        # shear cannot be a Mitsuba sensor at all.)
        from .passes import Camera

        cam = Camera(scene, frame)
        px, py = mi.Float(idx % W) + 0.5, mi.Float(idx // W) + 0.5
        ray = mi.Ray3f(mi.Point3f(cam.origins(px, py)), mi.Vector3f(cam.direction(px, py)))
    si = geometry.ray_intersect(ray)
    return ray, si


def shapeless(scene: Scene, frame: int) -> list[bool]:
    """Per UsdLux light: is its Mitsuba counterpart an emitter without a shape (point,
    directional, a tiny sphere as a point)? Such a light neither occludes nor is hit by a ray."""
    from core.emitters import scene_bounds

    lo, hi = scene_bounds(scene, frame)
    radius = max(0.5 * float(np.linalg.norm(hi - lo)), 1e-3)
    return [
        light.shaping is None and "emitter" not in light_dict(light, frame, radius) for light in scene.lights
    ]  # shaped lights: own_reference.py, never a lighting scene


def groups(scene: Scene, frame: int = 0) -> list[tuple[list[int], bool]]:
    """(UsdLux light indices, emissive meshes on) of each lighting scene: one scene per light with
    a shape, one for all the shapeless lights (they cannot shadow or be hit, so sharing a scene is
    exact, and Mitsuba's emitter sampling among them is unbiased), one for the emissive meshes."""
    emissive = bool(scene.emissive_meshes)
    shaped = set(shaped_lights(scene))  # own_reference.py estimates these
    # a linked light lights some meshes only: a scene of its own, masked by them (linked_pixels)
    alone = [j for j in range(len(scene.lights)) if j not in shaped and scene.lights[j].light_link is not None]
    lights = [j for j in range(len(scene.lights)) if j not in shaped and j not in alone]
    return [([j], False) for j in alone] + _unlinked_groups(scene, frame, lights, emissive)


def _unlinked_groups(scene: Scene, frame: int, lights: list[int], emissive: bool) -> list[tuple[list[int], bool]]:
    if len(lights) <= PER_LIGHT_MAX:
        flat = shapeless(scene, frame)
        out = [([j], False) for j in lights if not flat[j]]
        if any(flat[j] for j in lights):
            out.append(([j for j in lights if flat[j]], False))
        if emissive:
            out.append(([], True))
        return out
    return [(lights, emissive)]


def shape_to_world(d: dict) -> np.ndarray:
    """The 4x4 to_world of a light shape's dict (light_dict): rect and disk carry it, a sphere
    its centre and radius."""
    if "to_world" in d:
        return np.array(d["to_world"].matrix, dtype=np.float64).reshape(4, 4)
    m = np.diag([d["radius"]] * 3 + [1.0])
    m[:3, 3] = d["center"]
    return m


class LightingScenes:
    """The lighting scenes of one frame. A single-light scene is built once per kind of light
    shape (rectangle, disk, sphere) and re-targeted to each further light of that kind through
    mi.traverse (transform and radiance): one scene build instead of one per light, and, since
    traversed parameters are opaque, one compiled integrator kernel per kind instead of one per
    light (loaded from a dict, a rectangle's transform is a literal of the kernel)."""

    def __init__(self, scene: Scene, frame: int):
        from core.emitters import scene_bounds

        self.scene, self.frame = scene, frame
        lo, hi = scene_bounds(scene, frame)
        self.radius = max(0.5 * float(np.linalg.norm(hi - lo)), 1e-3)
        self.templates: dict[str, tuple] = {}

    def get(self, lights: list[int], emissive: bool):
        """(mi.Scene, its meshes in IR order) lit by `lights` (+ the emissive meshes)."""
        d = light_dict(self.scene.lights[lights[0]], self.frame, self.radius) if len(lights) == 1 else None
        if emissive or d is None or "emitter" not in d:
            return lighting_scene(self.scene, self.frame, lights, emissive)
        kind = d["type"]
        if kind not in self.templates:
            lit, meshes = lighting_scene(self.scene, self.frame, lights, False)
            self.templates[kind] = (lit, meshes, lights[0], mi.traverse(lit))
        lit, meshes, first, params = self.templates[kind]
        params[f"light_{first}.to_world"] = mi.AffineTransform4f(shape_to_world(d).tolist())
        params[f"light_{first}.emitter.radiance.value"] = mi.Color3f(*d["emitter"]["radiance"]["value"])
        params.update()
        return lit, meshes


def group_power(scene: Scene, frame: int, lighting: list[tuple[list[int], bool]]) -> np.ndarray:
    """Each lighting scene's emitted power: the sum of its emitters' records' `power` (the same
    figure the methods' alias table picks by); emissive triangles carry source -1 - mesh."""
    from core.emitters import FIELDS, emitter_records

    records = emitter_records(scene, frame)
    power = np.maximum(records[:, FIELDS["power"]].astype(np.float64), 0.0)
    source = records[:, FIELDS["source"]].astype(np.int64)
    out = []
    for lights, emissive in lighting:
        keep = np.isin(source, lights) | ((source < 0) if emissive else False)
        out.append(float(power[keep].sum()))
    return np.asarray(out)


MIN_SAMPLES = 2  # per lighting scene: its variance of the mean needs two samples


def allocate(spp: int, power: np.ndarray) -> list[int]:
    """Samples a pixel of each lighting scene: spp in proportion to `power` (largest remainders),
    at least MIN_SAMPLES each; the total is spp, or MIN_SAMPLES x scenes when spp is smaller.
    Any allocation fixed in advance is unbiased (each scene's mean is); power is the proxy the
    methods also sample by. Scenes without power get an equal share of nothing but the minimum."""
    G = len(power)
    if G == 0:
        return []
    total = max(int(spp), MIN_SAMPLES * G)
    weight = power if power.sum() > 0 else np.ones(G)
    ideal = total * weight / weight.sum()
    n = np.maximum(MIN_SAMPLES, np.floor(ideal)).astype(np.int64)
    while n.sum() > total:  # the minimum pushed the sum over: take from the largest surplus
        over = np.where(n > MIN_SAMPLES, n - ideal, -np.inf)
        n[int(np.argmax(over))] -= 1
    while n.sum() < total:  # largest remainders first
        n[int(np.argmax(ideal - n))] += 1
    return n.tolist()


def linked_pixels(scene: Scene, light, si, shapes):
    """The pixels whose primary hit is on a mesh the linked `light` illuminates (UsdLux light
    linking, core/light_links.py): elsewhere its direct light is 0."""
    from core.light_links import mesh_key

    links = set(light.light_link)
    lit = mi.Bool(False)
    for mesh, shape in zip(scene.meshes, shapes):
        if mesh_key(mesh.path) in links:
            lit |= si.shape == mi.ShapePtr(shape)
    return lit & si.is_valid()


def shaded_pixels(lit, lit_meshes, start, direction, valid):
    """The pixels whose integrator ray hits a mesh at x_q in this lighting scene.

    A light shape at x_q itself (a light touching or coplanar with the surface) may be hit by the
    integrator's ray instead of x_q. A light's contribution to a point in its own plane is 0
    (cos_y = 0), so those pixels get 0 from this scene. The probe is the integrator's own
    intersection call (same ray, same flags, coherent), so it sees the hit the integrator will
    see, whichever of two coplanar surfaces wins."""
    probe = lit.ray_intersect(mi.Ray3f(mi.Point3f(start), direction), ray_flags=mi.RayFlags.All, coherent=True)
    on_mesh = mi.Bool(False)
    for shape in lit_meshes:
        on_mesh |= probe.shape == mi.ShapePtr(shape)
    shaded = valid & probe.is_valid() & on_mesh
    dr.eval(shaded)
    return shaded


def scene_moments(lit, integrator, start, direction, shaded, n_g: int, seed_of_batch):
    """n_g integrator samples a pixel on `lit`: per pixel (mean, variance of the mean), (N, 3)."""
    N = dr.width(shaded)
    s1, s2 = np.zeros((N, 3)), np.zeros((N, 3))
    done, b = 0, 0
    batch = max(1, min(n_g, LANES // max(N, 1)))
    while done < n_g:
        n = min(batch, n_g - done)
        lane = dr.arange(mi.UInt32, N * n)
        # opaque: the lane count, seed and light scene are kernel inputs, not literals, so
        # one compiled integrator kernel serves every lighting scene, batch and seed
        pix = lane // dr.opaque(mi.UInt32, n)
        o = mi.Point3f(dr.gather(mi.Vector3f, start, pix))
        d = dr.gather(mi.Vector3f, direction, pix)
        active = dr.gather(mi.Bool, shaded, pix)
        sampler = mi.load_dict({"type": "independent"})
        sampler.seed(dr.opaque(mi.UInt32, seed_of_batch(b)), N * n)
        L, _, _ = integrator.sample(lit, sampler, mi.Ray3f(o, d), None, active)
        L = dr.select(active, L, 0.0)
        dr.eval(L)  # one kernel for the three channels (each .numpy() would rerun it)
        # per-pixel moments on the device (lanes are pixel-major), in double: E[x^2] - E[x]^2
        # cancels too much in float32
        x = [mi.Float64(L.x), mi.Float64(L.y), mi.Float64(L.z)]
        sums = [dr.block_sum(c, n) for c in x] + [dr.block_sum(c * c, n) for c in x]
        dr.eval(*sums)
        s1 += np.stack([v.numpy() for v in sums[:3]], -1)
        s2 += np.stack([v.numpy() for v in sums[3:]], -1)
        done += n
        b += 1
    m = s1 / n_g
    return m, np.maximum(s2 / n_g - m * m, 0.0) / (n_g - 1)


def render_reference(scene: Scene, frame: int, spp: int, seed: int, image_frame: int):
    """One reference frame: (rgb, var of the mean, samples, light conflicts, VPL share, samples
    per lighting scene)."""
    if cone_lights(scene):
        raise ValueError(
            "a distant light with angle > 0 has no exact Mitsuba emitter: "
            + ", ".join(l.path for l in cone_lights(scene))
        )
    W, H = scene.resolution
    N = W * H
    geometry, shapes = geometry_scene(scene, frame)
    ray, si = pixel_rays(scene, geometry, frame)
    valid = si.is_valid()
    t = dr.select(valid, si.t, 0.0)
    k = t * (1.0 - START_BEFORE_HIT)
    start = mi.Vector3f(ray.o.x + ray.d.x * k, ray.o.y + ray.d.y * k, ray.o.z + ray.d.z * k)
    direction = mi.Vector3f(ray.d.x, ray.d.y, ray.d.z)
    dr.eval(start, direction, valid)
    valid_pixels = int(valid.numpy().sum())
    integrator = mi.load_dict({"type": "direct", "emitter_samples": 1, "bsdf_samples": BSDF_SAMPLES})
    mean = np.zeros((N, 3))
    var = np.zeros((N, 3))
    samples = 0
    conflicts = 0
    scenes = groups(scene, frame)
    allocation = allocate(spp, group_power(scene, frame, scenes))
    lighting = LightingScenes(scene, frame)
    for g, ((lights, emissive), n_g) in enumerate(zip(scenes, allocation)):
        lit, lit_meshes = lighting.get(lights, emissive)
        shaded = shaded_pixels(lit, lit_meshes, start, direction, valid)
        if len(lights) == 1 and scene.lights[lights[0]].light_link is not None:
            shaded &= linked_pixels(scene, scene.lights[lights[0]], si, shapes)
        count = int(shaded.numpy().sum())
        conflicts += valid_pixels - count
        samples += count * n_g  # the integrator runs on shaded pixels only (active lanes)
        m, v = scene_moments(
            lit, integrator, start, direction, shaded, n_g, lambda b, g=g: hash((seed, image_frame, g, b)) & 0x7FFFFFFF
        )
        mean += m
        var += v
    if shaped_lights(scene):
        m, v, rays = own_sampling_reference(
            scene, frame, shaped_lights(scene), spp, seed, image_frame, (geometry, shapes)
        )
        mean += m
        var += v
        samples += rays
    if any(l.type == "dome" for l in scene.lights):
        # A pixel whose camera ray leaves the scene sees the domes (the same lookup as every
        # backend's G-buffer: camera-visible radiance is not part of the integrand tested here).
        from core.emitters import emitter_records
        from core.environment import environment_table

        from .emitters import EmitterTable, scene_textures

        table = EmitterTable(
            emitter_records(scene, frame), texels=environment_table(scene), textures=scene_textures(scene)
        )
        sky = table.background(direction)
        sky = np.stack([sky.x.numpy(), sky.y.numpy(), sky.z.numpy()], -1).astype(np.float64)
        miss = ~valid.numpy().astype(bool)
        mean[miss] += sky[miss]
    vpl = {"shadow_rays": 0, "light_path_rays": 0, "count": 0}
    if scene.vpl is not None:
        # The VPLs' share: no Mitsuba emitter has a VPL's cosine lobe with the clamp on the
        # receiver-dependent geometry term, so it is this project's exact sum over every VPL
        # (zero variance), added to Mitsuba's estimate of the scene lights (README.md).
        from .instant_radiosity import vpl_sum

        rgb, rays, paths, count = vpl_sum(scene, frame, (geometry, shapes))
        mean += rgb.reshape(N, 3)
        vpl = {"shadow_rays": rays, "light_path_rays": paths, "count": count}
    return mean.reshape(H, W, 3), var.reshape(H, W, 3), samples, conflicts, vpl, allocation
