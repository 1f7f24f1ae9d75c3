"""What the scene preview draws, as pyvista geometry built from the scene IR at frame 0 (no
rendering here, so tests can measure it): meshes in their material's albedo (a textured mesh in
its texture's mean colour, an emissive one in its emission's hue), each light as its true shape
(rect: a rectangle of its width x height; disk: a disk of its radius; sphere: a sphere of its
radius; point: a small sphere; a ShapingAPI cone narrower than 90 degrees: a translucent cone of
that half-angle; distant: an arrow along its direction; dome: a sphere shell around the scene in
the dome's colours), and the camera's frustum. Light-local conventions as in the IR: emission
along local -Z, rect and disk in the local XY plane."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import pyvista as pv

from core.environment import latlong_texel
from core.rec709 import luminance

from ..images import srgb

LIGHT = (1.0, 0.83, 0.3)  # every light's shape: warm yellow
CONE = (1.0, 0.55, 0.1)
FRUSTUM = (0.3, 0.85, 1.0)
SKY_WHITE = 0.6


@dataclass
class Shape:
    kind: str  # "mesh", "rect light", "disk light", ..., "spot cone", "camera frustum"
    path: str  # the prim it comes from
    poly: pv.PolyData
    colour: tuple[float, float, float] | None  # None: per-vertex colours in poly["rgb"]
    opacity: float = 1.0
    outside_only: bool = False  # drawn in the outside view only (the frustum, a spot cone)
    cutaway: bool = False  # faces turned away from the viewer are culled (see into rooms)

    def style_key(self) -> tuple:
        """Shapes with equal keys can be merged into one actor (1000 sphere lights, one draw)."""
        return (self.kind.endswith("light"), self.colour, self.opacity, self.outside_only, self.cutaway)


def placed(template: pv.PolyData, m: np.ndarray, scale=1.0) -> pv.PolyData:
    """`template` scaled and moved by the 4x4 `m`, in numpy (pyvista's transform costs ~2 ms a
    call, which a scene of 1000 lights notices)."""
    pts = (np.asarray(template.points, np.float64) * scale) @ m[:3, :3].T + m[:3, 3]
    if template.n_lines and not template.n_faces:
        return pv.PolyData(pts, lines=template.lines)
    return pv.PolyData(pts, template.faces)


@functools.cache
def unit_sphere(theta: int, phi: int) -> pv.PolyData:
    return pv.Sphere(radius=1.0, theta_resolution=theta, phi_resolution=phi)


@functools.cache
def unit_disc() -> pv.PolyData:
    return pv.Disc(center=(0, 0, 0), inner=0.0, outer=1.0, normal=(0, 0, 1), c_res=48)


def display(linear) -> tuple[float, float, float]:
    r, g, b = (float(c) for c in srgb(np.clip(np.asarray(linear, float), 0.0, 1.0)))
    return r, g, b


def mesh_colour(scene, mesh) -> tuple[float, float, float]:
    if np.any(mesh.emission > 0):
        return display(mesh.emission / max(float(mesh.emission.max()), 1e-9))
    if mesh.albedo_texture is not None and mesh.albedo_texture < len(scene.textures):
        return display(scene.textures[mesh.albedo_texture].pixels.reshape(-1, 3).mean(axis=0))
    if mesh.corner_albedo is not None and len(mesh.corner_albedo):
        return display(mesh.corner_albedo.reshape(-1, 3).mean(axis=0))
    return display(mesh.albedo)


def local_points(mesh) -> np.ndarray:
    """Frame 0's local positions (a deforming mesh may carry them per frame: (F, N, 3))."""
    p = np.asarray(mesh.positions, np.float64)
    return p[0] if p.ndim == 3 else p


def _mesh(scene, mesh) -> Shape:
    faces = np.hstack([np.full((len(mesh.indices), 1), 3), mesh.indices.astype(np.int64)]).ravel()
    poly = placed(pv.PolyData(local_points(mesh), faces), mesh.to_world[0])
    return Shape("mesh", mesh.path, poly, mesh_colour(scene, mesh), cutaway=True)


def _rect(w: float, h: float) -> pv.PolyData:
    pts = np.array([[-w / 2, -h / 2, 0], [w / 2, -h / 2, 0], [w / 2, h / 2, 0], [-w / 2, h / 2, 0]], float)
    return pv.PolyData(pts, np.array([4, 0, 1, 2, 3]))


def spot_cone(half_angle_deg: float, height: float) -> pv.PolyData:
    """Light-local: apex at the origin, opening along -Z with the given half-angle."""
    radius = height * math.tan(math.radians(half_angle_deg))
    # vtkConeSource's apex is at center + direction * height / 2
    return pv.Cone(center=(0, 0, -height / 2), direction=(0, 0, 1), height=height, radius=radius, resolution=32)


def _light_shape(light, m: np.ndarray, marker: float) -> pv.PolyData | None:
    if light.type == "rect":
        return placed(_rect(light.width, light.height), m)
    if light.type == "disk":
        return placed(unit_disc(), m, light.radius)
    if light.type == "sphere" and light.radius > 0:
        return placed(unit_sphere(16, 12), m, light.radius)
    if light.type in ("sphere", "point"):
        return placed(unit_sphere(10, 8), m, marker)
    return None


def direction(m: np.ndarray) -> np.ndarray:
    """World direction of local -Z (the emission axis) under the 4x4 `m`."""
    d = -m[:3, 2]
    return d / (np.linalg.norm(d) or 1.0)


def _dome(light, centre: np.ndarray, radius: float) -> Shape:
    shell = pv.Sphere(radius=radius, center=centre, theta_resolution=48, phi_resolution=24)
    tex = light.texture
    if tex is None:
        colour = np.broadcast_to(np.asarray(light.radiance, float), (shell.n_points, 3))
    else:
        rot = light.to_world[0][:3, :3]
        d = (shell.points - centre) / radius
        local = d @ np.linalg.inv(rot).T  # world -> dome-local directions
        local /= np.linalg.norm(local, axis=1, keepdims=True)
        colour = tex.reshape(-1, 3)[latlong_texel(local, tex.shape[1], tex.shape[0])]
    # the sky is a backdrop: its brightest (99th percentile) shown at SKY_WHITE, not blinding
    scale = float(np.percentile(luminance(colour), 99)) / SKY_WHITE or 1.0
    shell["rgb"] = srgb(np.clip(np.asarray(colour, float) / scale, 0.0, 1.0))
    return Shape("dome light", light.path, shell, None, cutaway=True)


def light_shapes(light, centre: np.ndarray, extent: float) -> list[Shape]:
    m = light.to_world[0]
    if light.type == "dome":
        return [_dome(light, centre, 0.8 * extent)]
    if light.type == "distant":
        d = direction(m)
        start = centre - d * 0.75 * extent
        arrow = pv.Arrow(start=start, direction=d, scale=0.45 * extent, tip_length=0.3, shaft_radius=0.04)
        return [Shape("distant light", light.path, arrow, LIGHT)]
    shapes = [Shape(f"{light.type} light", light.path, _light_shape(light, m, 0.012 * extent), LIGHT)]
    if light.type in ("rect", "disk"):  # one-sided: show which way it emits
        tip = m[:3, 3] + direction(m) * 0.08 * extent
        shapes.append(Shape("emission axis", light.path, pv.Line(m[:3, 3], tip), CONE, outside_only=True))
    if light.shaping is not None and light.shaping.cone_angle_deg < 90.0:
        cone = placed(spot_cone(light.shaping.cone_angle_deg, 0.3 * extent), m)
        shapes.append(Shape("spot cone", light.path, cone, CONE, opacity=0.3, outside_only=True))
    return shapes


def frustum(camera, aspect: float, depth: float) -> Shape:
    m = camera.to_world[0]
    ty = camera.tan_half_fov_y
    tx = ty * aspect
    local = np.array([[0, 0, 0]] + [[sx * tx * depth, sy * ty * depth, -depth] for sx, sy in _CORNERS], float)
    pts = local @ m[:3, :3].T + m[:3, 3]
    lines = [2, 0, 1, 2, 0, 2, 2, 0, 3, 2, 0, 4, 2, 1, 2, 2, 2, 3, 2, 3, 4, 2, 4, 1]
    return Shape("camera frustum", camera.path, pv.PolyData(pts, lines=np.array(lines)), FRUSTUM, outside_only=True)


_CORNERS = ((-1, -1), (1, -1), (1, 1), (-1, 1))


def bounds(scene) -> tuple[np.ndarray, float]:
    """(centre, diagonal) of the meshes, the positioned lights and the camera at frame 0."""
    pts = [local_points(m) @ m.to_world[0][:3, :3].T + m.to_world[0][:3, 3] for m in scene.meshes]
    pts += [lt.to_world[0][:3, 3][None] for lt in scene.lights if lt.type not in ("dome", "distant")]
    pts.append(scene.camera.to_world[0][:3, 3][None])
    p = np.concatenate(pts)
    lo, hi = p.min(axis=0), p.max(axis=0)
    return (lo + hi) / 2, max(float(np.linalg.norm(hi - lo)), 1e-3)


def scene_shapes(scene) -> list[Shape]:
    centre, extent = bounds(scene)
    w, h = scene.resolution
    shapes = [_mesh(scene, m) for m in scene.meshes if len(m.indices)]
    for light in scene.lights:
        shapes += light_shapes(light, centre, extent)
    cam = scene.camera.to_world[0][:3, 3]
    depth = max(0.25 * extent, 0.5 * float(np.linalg.norm(centre - cam)))
    shapes.append(frustum(scene.camera, w / h, depth))
    return shapes
