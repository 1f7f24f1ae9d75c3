"""Flatten the IR's lights and emissive meshes into world-space emitter records, one array per frame.

Every backend samples the same records (the interchange carries them), so light sampling is
defined once: pick a record in proportion to `power` through an alias table, then a point on it.
A record is EMITTER_FLOATS float32 values; the layout is docs/interchange.md's "Emitter record".
"""

from __future__ import annotations

import functools

import numpy as np

from .emission_texture import cached_footprint_means
from .emitter_shaping import shaped_flux_fraction, shaping_fields
from .environment import dome_offsets, dome_power_weight
from .ir import Scene
from .light_links import light_groups
from .rec709 import luminance

EMITTER_FLOATS = 32
TYPE_CODE = {"rect": 0, "disk": 1, "sphere": 2, "distant": 3, "point": 4, "triangle": 5, "vpl": 6, "dome": 7}
# Record fields: name -> slice. The C++ and GLSL readers use the same offsets.
FIELDS: dict[str, int | slice] = {
    "type": 0,
    "p": slice(1, 4),
    "a": slice(4, 7),
    "b": slice(7, 10),
    "n": slice(10, 13),
    "radiance": slice(13, 16),
    "param": 16,
    "measure": 17,
    "power": 18,
    "source": 19,
    # UsdLux.ShapingAPI (core/emitter_shaping.py): primary axis (unit, world), cone cutoff
    # and smooth start (radians), focus exponent, focus tint, shaped flag (0: no shaping).
    "axis": slice(20, 23),
    "cone_cutoff": 23,
    "cone_smooth_start": 24,
    "focus": 25,
    "focus_tint": slice(26, 29),
    "shaped": 29,
    # Textured emitters (triangle records only; core/emission_texture.py): the uvs of the
    # corners p, p + a, p + b (in the shaping slots, which triangles leave unused), the texture
    # index and a textured flag (0: radiance is the constant above). Radiance at barycentrics
    # (b1, b2) of p + a, p + b: radiance x bilinear texture(uv interpolated the same way).
    "uv": slice(20, 26),
    "texture": 30,
    "textured": 31,
    # UsdLux lights (not triangles, not VPLs): the light's link group (core/light_links.py), 0
    # when it illuminates every surface. Triangles keep slot 30 for their texture.
    "link_group": 30,
}


def _xform_point(m: np.ndarray, p) -> np.ndarray:
    return (m @ np.append(np.asarray(p, dtype=np.float64), 1.0))[:3]


def _xform_vector(m: np.ndarray, v) -> np.ndarray:
    return m[:3, :3] @ np.asarray(v, dtype=np.float64)


def scene_bounds(scene: Scene, frame: int) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for mesh in scene.meshes:
        world = mesh.world_positions(frame)
        lo, hi = np.minimum(lo, world.min(axis=0)), np.maximum(hi, world.max(axis=0))
    if scene.instances:  # PointInstancer rows count as the copies they stand for
        ilo, ihi = _instance_bounds(scene, frame)
        lo, hi = np.minimum(lo, ilo), np.maximum(hi, ihi)
    if not np.all(np.isfinite(lo)):
        lo = hi = np.zeros(3)
    return lo, hi


def _record(
    kind,
    p,
    a=(0, 0, 0),
    b=(0, 0, 0),
    n=(0, 0, 0),
    radiance=(0, 0, 0),
    param=0.0,
    measure=0.0,
    power=0.0,
    source=0,
    shaping=None,
) -> np.ndarray:
    """One record in the layout of docs/interchange.md (float64; the caller stacks them)."""
    r = np.zeros(EMITTER_FLOATS, dtype=np.float64)
    r[0] = TYPE_CODE[kind]
    r[FIELDS["p"]], r[FIELDS["a"]], r[FIELDS["b"]], r[FIELDS["n"]] = p, a, b, n
    r[FIELDS["radiance"]] = radiance
    r[16], r[17], r[18], r[19] = param, measure, power, source
    if shaping is not None:
        r[20:30] = shaping
        # the pick weight follows the flux the cone and focus let out
        r[18] = power * shaped_flux_fraction(r, one_sided=kind in ("rect", "disk"))
    return r


def _light_record(light, index: int, frame: int, offsets: dict, scene_radius: float, group: int = 0) -> np.ndarray:
    """The record of UsdLux light number `index` at `frame`, in link group `group`."""
    row = _unlinked_light_record(light.at(frame), index, frame, offsets, scene_radius)
    row[FIELDS["link_group"]] = group
    return row


def _unlinked_light_record(light, index: int, frame: int, offsets: dict, scene_radius: float) -> np.ndarray:
    m = light.to_world[frame]
    L = np.asarray(light.radiance_at(frame), dtype=np.float64)
    shaping = None if light.shaping is None else shaping_fields(light.shaping, m)
    record = functools.partial(_record, shaping=shaping)
    if light.type == "dome":
        axes = m[:3, :3] / np.linalg.norm(m[:3, :3], axis=0)
        w, h = (0, 0) if light.texture is None else light.texture.shape[1::-1]
        return record(
            "dome",
            (offsets.get(index, 0), w, h),
            axes[:, 0],
            axes[:, 1],
            axes[:, 2],
            L,
            0.0,
            4 * np.pi,
            dome_power_weight(light) * np.pi * scene_radius**2,
            index,
        )
    elif light.type == "rect":
        a = _xform_vector(m, (light.width, 0, 0))
        b = _xform_vector(m, (0, light.height, 0))
        corner = _xform_point(m, (-light.width / 2, -light.height / 2, 0))
        cross = np.cross(a, b)
        area = float(np.linalg.norm(cross))
        return record("rect", corner, a, b, -cross / area, L, 0.0, area, luminance(L) * area * np.pi, index)
    elif light.type == "disk":
        a = _xform_vector(m, (light.radius, 0, 0))
        b = _xform_vector(m, (0, light.radius, 0))
        cross = np.cross(a, b)
        area = float(np.pi * np.linalg.norm(cross))
        return record(
            "disk",
            _xform_point(m, (0, 0, 0)),
            a,
            b,
            -cross / np.linalg.norm(cross),
            L,
            0.0,
            area,
            luminance(L) * area * np.pi,
            index,
        )
    elif light.type == "sphere":
        scale = float(np.mean(np.linalg.norm(m[:3, :3], axis=0)))
        r = light.radius * scale
        area = 4 * np.pi * r * r
        return record(
            "sphere",
            _xform_point(m, (0, 0, 0)),
            radiance=L,
            param=r,
            measure=area,
            power=luminance(L) * area * np.pi,
            source=index,
        )
    elif light.type == "point":
        return record("point", _xform_point(m, (0, 0, 0)), radiance=L, power=luminance(L) * 4 * np.pi, source=index)
    elif light.type == "distant":
        to_light = _xform_vector(m, (0, 0, 1))
        to_light /= np.linalg.norm(to_light)
        half = np.radians(light.angle_deg) / 2
        cos_half = float(np.cos(half))
        solid_angle = float(2 * np.pi * (1 - cos_half))
        irradiance = L * solid_angle if half > 0 else L
        return record(
            "distant",
            to_light,
            radiance=L,
            param=cos_half,
            measure=solid_angle,
            power=luminance(irradiance) * np.pi * scene_radius**2,
            source=index,
        )
    else:  # the loader only makes LIGHT_TYPES
        raise ValueError(f"{light.path}: unknown light type {light.type!r}")


def _mesh_emitter_block(scene: Scene, mesh_index: int, frame: int) -> np.ndarray | None:
    """The records of an emissive mesh's triangles at `frame` (None: the mesh emits nothing)."""
    mesh = scene.meshes[mesh_index]
    if not np.any(mesh.emission > 0):
        return None
    world = mesh.world_positions(frame)  # a deforming emitter's triangles follow its points
    tri = world[mesh.indices.astype(np.int64)]
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    cross = np.cross(e1, e2)
    if mesh.left_handed:
        cross = -cross
    double_area = np.linalg.norm(cross, axis=1)
    keep = double_area > 0  # degenerate triangles emit nothing and are never sampled
    L = np.asarray(mesh.emission, dtype=np.float64)
    # one block of records for all of the mesh's triangles (a per-triangle loop took
    # seconds on thousands of emissive triangles)
    t = np.nonzero(keep)[0]
    area = 0.5 * double_area[t]
    block = np.zeros((len(t), EMITTER_FLOATS), dtype=np.float64)
    block[:, 0] = TYPE_CODE["triangle"]
    block[:, FIELDS["p"]], block[:, FIELDS["a"]], block[:, FIELDS["b"]] = tri[t, 0], e1[t], e2[t]
    block[:, FIELDS["n"]] = cross[t] / double_area[t, None]
    block[:, FIELDS["radiance"]] = L
    lum = np.full(len(t), luminance(L))
    if mesh.emission_texture is not None and mesh.uvs is not None:  # power from the texels it can emit
        texels = cached_footprint_means(scene.textures[mesh.emission_texture], mesh.uvs)[t]
        lum = luminance(texels * L)
        block[:, FIELDS["uv"]] = mesh.uvs[t].reshape(-1, 6)
        block[:, FIELDS["texture"]], block[:, FIELDS["textured"]] = mesh.emission_texture, 1.0
    block[:, 17], block[:, 18], block[:, 19] = area, lum * area * np.pi, -1 - mesh_index
    return block


def _instance_bounds(scene: Scene, frame: int, chunk_points: int = 1 << 22) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) of every instance's world-space vertices at `frame`: exactly the copies' bounds
    (a transformed prototype box is looser under rotation), in chunks of ~chunk_points vertices."""
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for table in scene.instances:
        xf = table.to_world[0 if len(table.to_world) == 1 else frame]  # (N, 4, 4)
        for p in np.unique(table.prototype):
            rows, points = xf[table.prototype == p], scene.prototypes[p].positions.astype(np.float64)
            step = max(1, chunk_points // max(1, len(points)))
            for k in range(0, len(rows) if len(points) else 0, step):
                m = rows[k : k + step]
                world = np.einsum("nab,vb->nva", m[:, :3, :3], points) + m[:, None, :3, 3]
                lo, hi = np.minimum(lo, world.min(axis=(0, 1))), np.maximum(hi, world.max(axis=(0, 1)))
    return lo, hi


def emitter_records(scene: Scene, frame: int) -> np.ndarray:
    """(L, EMITTER_FLOATS) float32 records of every emitter at `frame` (VPLs are added by backends)."""
    lo, hi = scene_bounds(scene, frame)
    scene_radius = max(0.5 * float(np.linalg.norm(hi - lo)), 1e-3)
    offsets = dome_offsets(scene)
    # Domes first: a camera ray that misses looks up the domes alone, and a shader finds them
    # without walking every record (docs/interchange.md).
    order = sorted(enumerate(scene.lights), key=lambda il: il[1].type != "dome")
    groups = light_groups(scene)
    rows = [_light_record(light, index, frame, offsets, scene_radius, groups[index])[None] for index, light in order]
    rows += [b for k in range(len(scene.meshes)) if (b := _mesh_emitter_block(scene, k, frame)) is not None]
    if not rows:
        return np.zeros((0, EMITTER_FLOATS), dtype=np.float32)
    return np.concatenate(rows).astype(np.float32)
