"""The scene IR as Mitsuba 3 scenes (mi.load_dict).

- Meshes: mi.Mesh from the IR's arrays with world-space vertex positions of the frame (rebuilt
  per frame when a mesh moves or deforms: Mesh.points_per_frame), no vertex normals (flat, geometric normals as the IR), winding
  reversed for `left_handed` meshes so that Mitsuba's normal is the IR's front face; BSDF
  `twosided` + `diffuse` with the albedo; emissive meshes get an `area` emitter (one-sided, the
  front face) with the emission as radiance.
- Spatially varying albedo (reference's lighting scenes only; the passes read it through
  albedo.py): a mesh with corner albedo or a texture is unwelded (three vertices a triangle,
  the same positions; so is a textured emitter, whose `area` emitter's radiance is the same
  bitmap construction); corner albedo is the per-vertex attribute `vertex_color` read by a
  `mesh_attribute` texture; a texture is a `bitmap` (bilinear, raw) on per-vertex uvs whose
  `to_uv` flips v (Mitsuba's v runs down the image, the IR's up) and, for `black` wraps, maps
  into a one-texel black border under `clamp` (exact); the mesh's constant albedo is baked into
  the texels, and corner colours times a texture is a product texture (ProductTexture). Wrap
  modes that differ per axis (other than black with clamp) have no Mitsuba bitmap: refused.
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

from core.ir import Light, Mesh, Scene, Texture

from .env import load

mi, dr, _variant, _ = load()


def world_positions(mesh: Mesh, frame: int) -> np.ndarray:
    return mesh.world_positions(frame).astype(np.float32)  # the frame's points when it deforms


def rgb(value) -> dict:
    return {"type": "rgb", "value": [float(x) for x in value]}


def bsdf(reflectance: dict) -> dict:
    """Two-sided Lambertian with a reflectance texture dict (rgb(...) for a constant)."""
    return {"type": "twosided", "material": {"type": "diffuse", "reflectance": reflectance}}


class ProductTexture(mi.Texture):
    """The product of two textures (corner colours x bitmap): Mitsuba has no such plugin."""

    def __init__(self, props):
        mi.Texture.__init__(self, props)
        self.a, self.b = props["a"], props["b"]

    def eval(self, si, active=True):
        return self.a.eval(si, active) * self.b.eval(si, active)

    def mean(self):
        return self.a.mean() * self.b.mean()


mi.register_texture("visreuse_product", lambda props: ProductTexture(props))


def bitmap_texture(texture: Texture, tint) -> dict:
    """The IR texture (times the constant `tint`) as a Mitsuba bitmap with the IR's uv convention."""
    ws, wt = texture.wrap_s, texture.wrap_t
    if ws == wt and ws != "black":
        mode, pad_s, pad_t = ws, False, False
    elif {ws, wt} <= {"black", "clamp"}:
        mode, pad_s, pad_t = "clamp", ws == "black", wt == "black"
    else:
        raise ValueError(
            f"texture {texture.path}: wrap_s {ws!r} with wrap_t {wt!r} has no Mitsuba bitmap "
            "(one wrap mode for both axes)"
        )
    pixels = np.asarray(texture.pixels, np.float32) * np.asarray(tint, np.float32)
    h, w = pixels.shape[:2]
    pixels = np.pad(pixels, ((int(pad_t), int(pad_t)), (int(pad_s), int(pad_s)), (0, 0)))
    # u' = su u + ou; v' = sv (1 - v) + ov; a padded axis of N texels: x' = (x N + 1) / (N + 2).
    su, ou = (w / (w + 2), 1 / (w + 2)) if pad_s else (1.0, 0.0)
    sv, ov = (h / (h + 2), 1 / (h + 2)) if pad_t else (1.0, 0.0)
    to_uv = mi.ScalarTransform3f(mi.ScalarMatrix3f([[su, 0, ou], [0, -sv, sv + ov], [0, 0, 1]]))
    return {
        "type": "bitmap",
        "bitmap": mi.Bitmap(np.ascontiguousarray(pixels)),
        "raw": True,
        "filter_type": "bilinear",
        "wrap_mode": mode,
        "to_uv": to_uv,
    }


def varying_albedo(mesh: Mesh) -> bool:
    return mesh.corner_albedo is not None or mesh.albedo_texture is not None


def reflectance(mesh: Mesh, textures) -> dict:
    corners = {"type": "mesh_attribute", "name": "vertex_color"}
    if mesh.albedo_texture is None:
        return corners if mesh.corner_albedo is not None else rgb(mesh.albedo)
    if mesh.corner_albedo is None:
        return bitmap_texture(textures[mesh.albedo_texture], mesh.albedo)
    return {"type": "visreuse_product", "a": corners, "b": bitmap_texture(textures[mesh.albedo_texture], (1, 1, 1))}


def make_mesh(mesh: Mesh, frame: int, name: str, emitter: bool, textures=None):
    """textures: the scene's, to give the mesh its spatially varying albedo (None: the constant
    albedo only, as the geometry scene needs)."""
    varying = textures is not None and varying_albedo(mesh)
    glowing = textures is not None and emitter and mesh.emission_texture is not None
    props = mi.Properties()
    surface = reflectance(mesh, textures) if varying else rgb(mesh.albedo)
    props["bsdf"] = mi.load_dict(bsdf(surface))
    if emitter:  # a textured emitter: Mitsuba's area emitter reads the bitmap itself at the uv
        radiance = bitmap_texture(textures[mesh.emission_texture], mesh.emission) if glowing else rgb(mesh.emission)
        props["emitter"] = mi.load_dict({"type": "area", "radiance": radiance})
    world = world_positions(mesh, frame)
    faces = mesh.indices.astype(np.uint32)
    if varying or glowing:  # unwelded: one vertex per triangle corner, carrying that corner's attributes
        world = world[faces.ravel()]
        faces = np.arange(3 * len(faces), dtype=np.uint32).reshape(-1, 3)
    if mesh.left_handed:
        faces = faces[:, [0, 2, 1]]
    textured = (varying and mesh.albedo_texture is not None) or glowing
    m = mi.Mesh(name, len(world), len(faces), has_vertex_normals=False, has_vertex_texcoords=textured, props=props)
    params = mi.traverse(m)
    params["vertex_positions"] = mi.Float(world.ravel())
    params["faces"] = mi.UInt32(faces.ravel())
    if textured:
        params["vertex_texcoords"] = mi.Float(np.asarray(mesh.uvs, np.float32).ravel())
    params.update()
    if varying and mesh.corner_albedo is not None:
        m.add_attribute("vertex_color", 3, mi.Float(np.asarray(mesh.corner_albedo, np.float32).ravel()))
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
    return {
        "type": "perspective",
        "fov_axis": "y",
        "fov": math.degrees(2 * math.atan(scene.camera.lens_at(frame)[0])),
        "near_clip": float(scene.camera.near),
        "far_clip": float(scene.camera.far),
        "to_world": mi.ScalarTransform4f(to_world.tolist()),
        "sampler": {"type": "independent", "sample_count": 1},
        "film": {
            "type": "hdrfilm",
            "width": int(w),
            "height": int(h),
            "rfilter": {"type": "box"},
            "pixel_format": "rgb",
        },
    }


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


TINY_SPHERE = 1e-3  # sphere lights smaller than this times the scene radius become points


def light_dict(light: Light, frame: int, scene_radius: float = 1.0) -> dict:
    """One UsdLux light as a Mitsuba shape+area emitter or a delta emitter (world space)."""
    light = light.at(frame)  # its radiance and shape inputs of this frame
    m = light.to_world[frame]
    black = {"type": "diffuse", "reflectance": rgb((0, 0, 0))}
    if light.type in ("rect", "disk"):
        # Mitsuba's rectangle spans [-1, 1]^2 and the disk has radius 1, both in local XY with the
        # normal +Z; UsdLux emits along local -Z: scale, then flip Z (and X to stay right-handed).
        sx = light.width / 2 if light.type == "rect" else light.radius
        sy = light.height / 2 if light.type == "rect" else light.radius
        local = np.diag([-sx, sy, -1.0, 1.0])
        return {
            "type": "rectangle" if light.type == "rect" else "disk",
            "to_world": mi.ScalarTransform4f((m @ local).tolist()),
            "bsdf": black,
            "emitter": {"type": "area", "radiance": rgb(light.radiance_at(frame))},
        }
    if light.type == "sphere":
        scale = float(np.mean(np.linalg.norm(m[:3, :3], axis=0)))
        r = light.radius * scale
        if r < TINY_SPHERE * scene_radius:
            # Mitsuba samples a sphere by its cone of directions in float32: for a sphere this
            # small cos(theta_max) rounds to 1 and the light vanishes. Its far field, a point
            # emitter of intensity L pi r^2, differs by O((r / d)^2) < 1e-6 at the distances here.
            return {
                "type": "point",
                "position": [float(x) for x in m[:3, 3]],
                "intensity": rgb(np.asarray(light.radiance_at(frame)) * np.pi * r * r),
            }
        return {
            "type": "sphere",
            "center": [float(x) for x in m[:3, 3]],
            "radius": float(light.radius * scale),
            "bsdf": black,
            "emitter": {"type": "area", "radiance": rgb(light.radiance_at(frame))},
        }
    if light.type == "point":
        return {"type": "point", "position": [float(x) for x in m[:3, 3]], "intensity": rgb(light.radiance_at(frame))}
    if light.type == "distant":
        if light.angle_deg > 0:
            raise ValueError(f"{light.path}: a distant light with angle > 0 has no exact Mitsuba emitter")
        to_light = m[:3, :3] @ np.array([0.0, 0.0, 1.0])
        to_light /= np.linalg.norm(to_light)
        return {
            "type": "directional",
            "direction": [float(-x) for x in to_light],
            "irradiance": rgb(light.radiance_at(frame)),
        }
    if light.type == "dome" and light.texture is None:
        # Mitsuba's `constant` emitter: the same radiance from every direction (exact).
        return {"type": "constant", "radiance": rgb(light.radiance_at(frame))}
    if light.type == "dome":
        return envmap_dict(light, frame)
    raise ValueError(
        f"{light.path}: no exact Mitsuba emitter for this {light.type} light "
        "(README.md: textured domes and shaped lights)"
    )


ENVMAP_UPSAMPLE = 4  # Mitsuba envmap texels per dome texel (each way)


def envmap_dict(light: Light, frame: int) -> dict:
    """A textured dome as Mitsuba's `envmap`, in the dome's own frame. Mitsuba's envmap (its
    envmap.cpp) reads a W' x H' bitmap bilinearly at u = atan2(x, -z) / 2pi (column c centred at
    u = (c + 1/2) / W') and v = acos(y) / pi (row j at v = j / (H' - 1), rows on the poles).
    Each of its pixels gets our texel (core/environment.py) in the direction of that pixel's
    sample point, times the light's radiance: the two maps agree at Mitsuba's sample points."""
    from core.environment import latlong_texel

    tex = light.texture
    h, w = tex.shape[0] * ENVMAP_UPSAMPLE, tex.shape[1] * ENVMAP_UPSAMPLE
    u = (np.arange(w) + 0.5) / w
    theta = np.pi * np.arange(h) / (h - 1)
    phi = 2 * np.pi * u
    st, ct = np.sin(theta)[:, None], np.cos(theta)[:, None]
    d = np.stack([np.sin(phi)[None, :] * st, np.broadcast_to(ct, (h, w)), -np.cos(phi)[None, :] * st], -1)
    texel = latlong_texel(d.reshape(-1, 3), tex.shape[1], tex.shape[0])
    pixels = (tex.reshape(-1, 3)[texel] * np.asarray(light.radiance_at(frame), np.float64)).reshape(h, w, 3)
    m = light.to_world[frame].copy()
    m[:3, :3] = m[:3, :3] / np.linalg.norm(m[:3, :3], axis=0)  # the dome's axes, as emitters.py
    m[:3, 3] = 0.0
    return {
        "type": "envmap",
        "bitmap": mi.Bitmap(pixels.astype(np.float32)),
        "to_world": mi.ScalarTransform4f(m.tolist()),
    }


def lighting_scene(scene: Scene, frame: int, lights: list[int], emissive_meshes: bool):
    """Every mesh (geometry: it occludes), the given UsdLux lights, and area emitters on the
    emissive meshes when `emissive_meshes` (for the reference's integrator)."""
    d = {"type": "scene"}
    meshes = []
    for i, mesh in enumerate(scene.meshes):
        d[f"mesh_{i}"] = make_mesh(
            mesh,
            frame,
            f"mesh_{i}",
            emitter=emissive_meshes and bool(np.any(mesh.emission > 0)),
            textures=scene.textures,
        )
        meshes.append(d[f"mesh_{i}"])
    from core.emitters import scene_bounds

    lo, hi = scene_bounds(scene, frame)
    radius = max(0.5 * float(np.linalg.norm(hi - lo)), 1e-3)
    for j in lights:
        d[f"light_{j}"] = light_dict(scene.lights[j], frame, radius)
    return mi.load_dict(d), meshes
