"""The scene IR as Mitsuba 3 scenes (mi.load_dict).

- Meshes: mi.Mesh from the IR's arrays with world-space vertex positions of the frame (rebuilt
  per frame when a mesh moves), no vertex normals (flat, geometric normals as the IR), winding
  reversed for `left_handed` meshes so that Mitsuba's normal is the IR's front face; BSDF
  `twosided` + `diffuse` with the albedo; emissive meshes get an `area` emitter (one-sided, the
  front face) with the emission as radiance.
- UsdLux lights (only in the reference's lighting scenes): rect -> `rectangle` shape, disk ->
  `disk` shape, sphere -> `sphere` shape, each with an `area` emitter (radiance L) and a
  `null`-free black BSDF; point -> `point` emitter (intensity W/sr); distant with angle 0 ->
  `directional` (irradiance). A distant light with a cone (angle > 0) has no exact Mitsuba
  counterpart: the reference refuses it. A constant DomeLight -> `constant`; a textured one ->
  `envmap` (envmap_dict: our piecewise-constant lat-long map point-sampled at Mitsuba's own grid,
  ENVMAP_UPSAMPLE times finer, so its bilinear filter departs from it only in thin seams).
- Sensor: `perspective` with fov_axis y, fov = 2 atan(tan_half_fov_y), a box filter and the
  scene's pixel grid; to_world = camera_to_world @ diag(-1, 1, -1, 1) (Mitsuba looks along +Z
  with +X to the left, USD along -Z with +X to the right), so that sampling film position
  ((px + 0.5) / W, (py + 0.5) / H) gives pipeline/camera_rays.primary_ray(px, py).

UsdLux lights are not geometry in visreuse, so the scene that primary and shadow rays are
traced against (the "geometry scene") holds the meshes only; light shapes exist only in the
reference's lighting scenes (reference.py says how the camera and shadow rays avoid them).
"""
from __future__ import annotations

import math

import numpy as np

from pipeline.ir import Light, Mesh, Scene

from .env import load

mi, dr, _variant, _ = load()


def world_positions(mesh: Mesh, frame: int) -> np.ndarray:
    m = mesh.to_world[frame]
    return (mesh.positions.astype(np.float64) @ m[:3, :3].T + m[:3, 3]).astype(np.float32)


def rgb(value) -> dict:
    return {"type": "rgb", "value": [float(x) for x in value]}


def bsdf(albedo) -> dict:
    return {"type": "twosided", "material": {"type": "diffuse", "reflectance": rgb(albedo)}}


def make_mesh(mesh: Mesh, frame: int, name: str, emitter: bool):
    props = mi.Properties()
    props["bsdf"] = mi.load_dict(bsdf(mesh.albedo))
    if emitter:
        props["emitter"] = mi.load_dict({"type": "area", "radiance": rgb(mesh.emission)})
    faces = mesh.indices.astype(np.uint32)
    if mesh.left_handed:
        faces = faces[:, [0, 2, 1]]
    m = mi.Mesh(name, len(mesh.positions), len(faces), has_vertex_normals=False, has_vertex_texcoords=False,
                props=props)
    params = mi.traverse(m)
    params["vertex_positions"] = mi.Float(world_positions(mesh, frame).ravel())
    params["faces"] = mi.UInt32(faces.ravel())
    params.update()
    return m


def is_rigid(m: np.ndarray, tol: float = 1e-5) -> bool:
    r = m[:3, :3]
    return bool(np.abs(r.T @ r - np.eye(3)).max() <= tol)


def rigid(m: np.ndarray) -> np.ndarray:
    """The nearest rigid transform (polar decomposition of the 3x3): Mitsuba's perspective sensor
    refuses scale, and interpolated USD camera xforms can carry a little shear."""
    if is_rigid(m):
        return m
    u, _, vt = np.linalg.svd(m[:3, :3])
    out = m.copy()
    out[:3, :3] = u @ vt
    return out


def sensor(scene: Scene, frame: int) -> dict:
    w, h = scene.resolution
    flip = np.diag([-1.0, 1.0, -1.0, 1.0])
    to_world = rigid(scene.camera.to_world[frame]) @ flip
    return {"type": "perspective", "fov_axis": "y",
            "fov": math.degrees(2 * math.atan(scene.camera.tan_half_fov_y)),
            "near_clip": float(scene.camera.near), "far_clip": float(scene.camera.far),
            "to_world": mi.ScalarTransform4f(to_world.tolist()),
            "sampler": {"type": "independent", "sample_count": 1},
            "film": {"type": "hdrfilm", "width": int(w), "height": int(h), "rfilter": {"type": "box"},
                     "pixel_format": "rgb"}}


def geometry_scene(scene: Scene, frame: int):
    """Meshes only (no emitters, no light shapes) and the sensor: what every ray of the methods
    is traced against. Returns (mi.Scene, [mi.Mesh in IR order])."""
    d = {"type": "scene", "sensor": sensor(scene, frame)}
    meshes = []
    for i, mesh in enumerate(scene.meshes):
        m = make_mesh(mesh, frame, f"mesh_{i}", emitter=False)
        d[f"mesh_{i}"] = m
        meshes.append(m)
    return mi.load_dict(d), meshes


def cone_lights(scene: Scene) -> list[Light]:
    return [l for l in scene.lights if l.type == "distant" and l.angle_deg > 0]


TINY_SPHERE = 1e-3        # sphere lights smaller than this times the scene radius become points


def light_dict(light: Light, frame: int, scene_radius: float = 1.0) -> dict:
    """One UsdLux light as a Mitsuba shape+area emitter or a delta emitter (world space)."""
    m = light.to_world[frame]
    black = {"type": "diffuse", "reflectance": rgb((0, 0, 0))}
    if light.type in ("rect", "disk"):
        # Mitsuba's rectangle spans [-1, 1]^2 and the disk has radius 1, both in local XY with the
        # normal +Z; UsdLux emits along local -Z: scale, then flip Z (and X to stay right-handed).
        sx = light.width / 2 if light.type == "rect" else light.radius
        sy = light.height / 2 if light.type == "rect" else light.radius
        local = np.diag([-sx, sy, -1.0, 1.0])
        return {"type": "rectangle" if light.type == "rect" else "disk",
                "to_world": mi.ScalarTransform4f((m @ local).tolist()), "bsdf": black,
                "emitter": {"type": "area", "radiance": rgb(light.radiance)}}
    if light.type == "sphere":
        scale = float(np.mean(np.linalg.norm(m[:3, :3], axis=0)))
        r = light.radius * scale
        if r < TINY_SPHERE * scene_radius:
            # Mitsuba samples a sphere by its cone of directions in float32: for a sphere this
            # small cos(theta_max) rounds to 1 and the light vanishes. Its far field, a point
            # emitter of intensity L pi r^2, differs by O((r / d)^2) < 1e-6 at the distances here.
            return {"type": "point", "position": [float(x) for x in m[:3, 3]],
                    "intensity": rgb(np.asarray(light.radiance) * np.pi * r * r)}
        return {"type": "sphere", "center": [float(x) for x in m[:3, 3]], "radius": float(light.radius * scale),
                "bsdf": black, "emitter": {"type": "area", "radiance": rgb(light.radiance)}}
    if light.type == "point":
        return {"type": "point", "position": [float(x) for x in m[:3, 3]], "intensity": rgb(light.radiance)}
    if light.type == "distant":
        if light.angle_deg > 0:
            raise ValueError(f"{light.path}: a distant light with angle > 0 has no exact Mitsuba emitter")
        to_light = m[:3, :3] @ np.array([0.0, 0.0, 1.0])
        to_light /= np.linalg.norm(to_light)
        return {"type": "directional", "direction": [float(-x) for x in to_light],
                "irradiance": rgb(light.radiance)}
    if light.type == "dome" and light.texture is None:
        # Mitsuba's `constant` emitter: the same radiance from every direction (exact).
        return {"type": "constant", "radiance": rgb(light.radiance)}
    if light.type == "dome":
        return envmap_dict(light, frame)
    raise ValueError(f"{light.path}: no exact Mitsuba emitter for this {light.type} light "
                     "(README.md: textured domes and shaped lights)")


ENVMAP_UPSAMPLE = 4       # Mitsuba envmap texels per dome texel (each way)


def envmap_dict(light: Light, frame: int) -> dict:
    """A textured dome as Mitsuba's `envmap`, in the dome's own frame. Mitsuba's envmap (its
    envmap.cpp) reads a W' x H' bitmap bilinearly at u = atan2(x, -z) / 2pi (column c centred at
    u = (c + 1/2) / W') and v = acos(y) / pi (row j at v = j / (H' - 1), rows on the poles).
    Each of its pixels gets our texel (pipeline/environment.py) in the direction of that pixel's
    sample point, times the light's radiance: the two maps agree at Mitsuba's sample points."""
    from pipeline.environment import latlong_texel
    tex = light.texture
    h, w = tex.shape[0] * ENVMAP_UPSAMPLE, tex.shape[1] * ENVMAP_UPSAMPLE
    u = (np.arange(w) + 0.5) / w
    theta = np.pi * np.arange(h) / (h - 1)
    phi = 2 * np.pi * u
    st, ct = np.sin(theta)[:, None], np.cos(theta)[:, None]
    d = np.stack([np.sin(phi)[None, :] * st, np.broadcast_to(ct, (h, w)), -np.cos(phi)[None, :] * st], -1)
    texel = latlong_texel(d.reshape(-1, 3), tex.shape[1], tex.shape[0])
    pixels = (tex.reshape(-1, 3)[texel] * np.asarray(light.radiance, np.float64)).reshape(h, w, 3)
    m = light.to_world[frame].copy()
    m[:3, :3] = m[:3, :3] / np.linalg.norm(m[:3, :3], axis=0)   # the dome's axes, as emitters.py
    m[:3, 3] = 0.0
    return {"type": "envmap", "bitmap": mi.Bitmap(pixels.astype(np.float32)),
            "to_world": mi.ScalarTransform4f(m.tolist())}


def lighting_scene(scene: Scene, frame: int, lights: list[int], emissive_meshes: bool):
    """Every mesh (geometry: it occludes), the given UsdLux lights, and area emitters on the
    emissive meshes when `emissive_meshes` (for the reference's integrator)."""
    d = {"type": "scene"}
    meshes = []
    for i, mesh in enumerate(scene.meshes):
        d[f"mesh_{i}"] = make_mesh(mesh, frame, f"mesh_{i}", emitter=emissive_meshes and bool(np.any(mesh.emission > 0)))
        meshes.append(d[f"mesh_{i}"])
    from pipeline.emitters import scene_bounds
    lo, hi = scene_bounds(scene, frame)
    radius = max(0.5 * float(np.linalg.norm(hi - lo)), 1e-3)
    for j in lights:
        d[f"light_{j}"] = light_dict(scene.lights[j], frame, radius)
    return mi.load_dict(d), meshes

