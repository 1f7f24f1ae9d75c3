"""`reference`: Mitsuba's own `direct` integrator (emitter sampling + BSDF sampling with MIS,
code this project did not write), driven sample by sample through integrator.sample() on rays
through the pixel centres.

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
   summed (direct light is linear in the lights), so no light shape ever occludes another light.
   With more lights all share one scene: light shapes may then shadow each other (documented; the
   scene's tests bound the effect).
3. A light shape at x_q itself (touching or coplanar with the surface): the integrator would hit
   the light instead of x_q; those pixels get 0 from that light's scene (exact for a coplanar
   light, whose cos_y is 0 on its plane) and are counted in render.json ("light_conflicts").
Variance of the mean: per-sample first and second moments, var = (E[x^2] - E[x]^2) / (spp - 1),
summed over the per-light scenes (independent estimates)."""
from __future__ import annotations

import numpy as np

from pipeline.ir import Scene

from .env import load
from .own_reference import own_sampling_reference, shaped_lights
from .scene import cone_lights, geometry_scene, is_rigid, lighting_scene

mi, dr, _variant, _ = load()

PER_LIGHT_MAX = 64
START_BEFORE_HIT = 1e-4      # of the hit distance
LANES = 1 << 20              # samples per kernel launch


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
        d = cam.direction(mi.Float(idx % W) + 0.5, mi.Float(idx // W) + 0.5)
        ray = mi.Ray3f(mi.Point3f(cam.origin), mi.Vector3f(d))
    si = geometry.ray_intersect(ray)
    return ray, si


def groups(scene: Scene) -> list[tuple[list[int], bool]]:
    """(UsdLux light indices, emissive meshes on) of each lighting scene; shaped lights are not
    in any (own_reference.py estimates them)."""
    emissive = bool(scene.emissive_meshes)
    lights = [j for j in range(len(scene.lights)) if j not in set(shaped_lights(scene))]
    if len(lights) <= PER_LIGHT_MAX:
        out = [([j], False) for j in lights]
        if emissive:
            out.append(([], True))
        return out
    return [(lights, emissive)]


def render_reference(scene: Scene, frame: int, spp: int, seed: int, image_frame: int):
    if cone_lights(scene):
        raise ValueError("a distant light with angle > 0 has no exact Mitsuba emitter: "
                         + ", ".join(l.path for l in cone_lights(scene)))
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
    integrator = mi.load_dict({"type": "direct", "emitter_samples": 1, "bsdf_samples": 1})
    mean = np.zeros((N, 3))
    var = np.zeros((N, 3))
    samples = 0
    conflicts = 0
    batch = max(1, min(spp, LANES // max(N, 1)))
    for g, (lights, emissive) in enumerate(groups(scene)):
        lit, lit_meshes = lighting_scene(scene, frame, lights, emissive)
        # A light shape at x_q itself (a light touching or coplanar with the surface) may be hit
        # by the integrator's ray instead of x_q. A light's contribution to a point in its own
        # plane is 0 (cos_y = 0), so those pixels get 0 from this scene. The probe is the
        # integrator's own intersection call (same ray, same flags, coherent), so it sees the hit
        # the integrator will see, whichever of two coplanar surfaces wins.
        probe = lit.ray_intersect(mi.Ray3f(mi.Point3f(start), direction), ray_flags=mi.RayFlags.All, coherent=True)
        on_mesh = mi.Bool(False)
        for shape in lit_meshes:
            on_mesh |= probe.shape == mi.ShapePtr(shape)
        shaded = valid & probe.is_valid() & on_mesh
        dr.eval(shaded)
        del probe
        conflicts += int(dr.count(valid & ~shaded)[0])
        dr.eval(shaded)
        shaded_pixels = int(dr.count(shaded)[0])
        s1, s2 = np.zeros((N, 3)), np.zeros((N, 3))
        done, b = 0, 0
        while done < spp:
            n = min(batch, spp - done)
            lane = dr.arange(mi.UInt32, N * n)
            pix = lane // n
            o = mi.Point3f(dr.gather(mi.Vector3f, start, pix))
            d = dr.gather(mi.Vector3f, direction, pix)
            active = dr.gather(mi.Bool, shaded, pix)
            r = mi.Ray3f(o, d)
            sampler = mi.load_dict({"type": "independent"})
            sampler.seed(hash((seed, image_frame, g, b)) & 0x7FFFFFFF, N * n)
            L, _, _ = integrator.sample(lit, sampler, r, None, active)
            L = dr.select(active, L, 0.0)
            x = np.stack([L.x.numpy(), L.y.numpy(), L.z.numpy()], -1).astype(np.float64).reshape(N, n, 3)
            s1 += x.sum(axis=1)
            s2 += (x * x).sum(axis=1)
            done += n
            b += 1
            samples += shaded_pixels * n   # the integrator runs on shaded pixels only (active lanes)
        m = s1 / spp
        mean += m
        if spp > 1:
            var += np.maximum(s2 / spp - m * m, 0.0) / (spp - 1)
    if shaped_lights(scene):
        m, v, rays = own_sampling_reference(scene, frame, shaped_lights(scene), spp, seed, image_frame,
                                            (geometry, shapes))
        mean += m
        var += v
        samples += rays
    if any(l.type == "dome" for l in scene.lights):
        # A pixel whose camera ray leaves the scene sees the domes (the same lookup as every
        # backend's G-buffer: camera-visible radiance is not part of the integrand tested here).
        from pipeline.emitters import emitter_records
        from pipeline.environment import environment_table
        from .emitters import EmitterTable
        sky = EmitterTable(emitter_records(scene, frame), texels=environment_table(scene)).background(direction)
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
    return mean.reshape(H, W, 3), var.reshape(H, W, 3), samples, conflicts, vpl
