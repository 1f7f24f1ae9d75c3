"""The versioned interchange between the pipeline and the native backends.

A scene is a folder with `scene.json` (the header, schema: docs/interchange.schema.json) and
`scene.bin` (raw little-endian buffers the header points into, each 16-byte aligned).
`write` and `read` round-trip the IR exactly; the C++ reader validates the same header.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np

from .emitters import EMITTER_FLOATS, emitter_records
from .environment import TEXEL_FLOATS, environment_table
from .ir import WRAP_MODES, Camera, Instances, Light, Mesh, Scene, Shaping, Texture, VplRequest
from .light_links import light_groups, mesh_mask

FORMAT = "visreuse-scene"
VERSION = 3  # 2: per-mesh corner albedo, uvs and albedo texture; top-level textures; shaped lights and domes
#              3: optional `prototypes` (mesh entries) and `instances` (instance tables); top-level `deforming_meshes`
#                (per-frame local points), per-mesh `emission_texture`, triangle emitter records'
#                uv/texture/textured slots
DTYPES = {"float32": "<f4", "float64": "<f8", "uint32": "<u4"}


class InterchangeError(ValueError):
    pass


class _BufferWriter:
    def __init__(self):
        self.chunks: list[bytes] = []
        self.table: dict[str, dict] = {}
        self.offset = 0

    def add(self, name: str, array: np.ndarray, dtype: str) -> str:
        data = np.ascontiguousarray(array, dtype=DTYPES[dtype]).tobytes()
        pad = (-self.offset) % 16
        self.chunks.append(b"\0" * pad)
        self.offset += pad
        self.table[name] = {"dtype": dtype, "shape": list(np.shape(array)), "offset": self.offset, "nbytes": len(data)}
        self.chunks.append(data)
        self.offset += len(data)
        return name


def _albedo_fields(buf: _BufferWriter, i: int, m: Mesh, texture_count: int, prefix: str = "mesh") -> dict:
    """A mesh's spatially varying albedo: optional buffers (null when the IR has None)."""
    t = len(m.indices)
    for name, array, inner in (("corner_albedo", m.corner_albedo, 3), ("uvs", m.uvs, 2)):
        if array is not None and np.shape(array) != (t, 3, inner):
            raise InterchangeError(f"mesh {m.path}: {name} has shape {np.shape(array)}, expected ({t}, 3, {inner})")
    if m.albedo_texture is not None:
        if not 0 <= m.albedo_texture < texture_count:
            raise InterchangeError(
                f"mesh {m.path}: albedo_texture {m.albedo_texture} is not one of the scene's {texture_count} textures"
            )
        if m.uvs is None:
            raise InterchangeError(f"mesh {m.path}: an albedo texture needs uvs")
    if m.emission_texture is not None and (not 0 <= m.emission_texture < texture_count or m.uvs is None):
        raise InterchangeError(
            f"mesh {m.path}: emission_texture {m.emission_texture} needs uvs and one of the scene's {texture_count} textures"
        )
    return {
        "corner_albedo": None
        if m.corner_albedo is None
        else buf.add(f"{prefix}{i}.corner_albedo", m.corner_albedo, "float32"),
        "uvs": None if m.uvs is None else buf.add(f"{prefix}{i}.uvs", m.uvs, "float32"),
        "albedo_texture": None if m.albedo_texture is None else int(m.albedo_texture),
        "emission_texture": None if m.emission_texture is None else int(m.emission_texture),
    }


def _deforming_entries(buf: _BufferWriter, scene: Scene) -> list[dict]:
    """{"mesh": index, "points": buffer (F, N, 3) float32} for each mesh with per-frame points."""
    out = []
    for i, m in enumerate(scene.meshes):
        if m.points_per_frame is None:
            continue
        want = (scene.frames, len(m.positions), 3)
        if np.shape(m.points_per_frame) != want:
            got = np.shape(m.points_per_frame)
            raise InterchangeError(f"mesh {m.path}: points_per_frame has shape {got}, expected {want}")
        out.append({"mesh": i, "points": buf.add(f"mesh{i}.points_per_frame", m.points_per_frame, "float32")})
    return out


def _texture_entry(buf: _BufferWriter, k: int, t: Texture) -> dict:
    if np.ndim(t.pixels) != 3 or np.shape(t.pixels)[2] != 3 or 0 in np.shape(t.pixels):
        raise InterchangeError(f"texture {t.path}: pixels have shape {np.shape(t.pixels)}, expected (H, W, 3)")
    for axis, mode in (("wrap_s", t.wrap_s), ("wrap_t", t.wrap_t)):
        if mode not in WRAP_MODES:
            raise InterchangeError(f"texture {t.path}: {axis} {mode!r} is not one of {', '.join(WRAP_MODES)}")
    return {
        "path": t.path,
        "wrap_s": t.wrap_s,
        "wrap_t": t.wrap_t,
        "pixels": buf.add(f"texture{k}.pixels", t.pixels, "float32"),
    }


def _instance_table(buf: _BufferWriter, k: int, t: Instances, scene: Scene) -> dict:
    """An instance table: row r places prototypes[prototype[r]] by to_world[f, r] (one static
    frame, or one per scene frame)."""
    n = len(t.prototype)
    if np.ndim(t.prototype) != 1 or (n and (np.min(t.prototype) < 0 or np.max(t.prototype) >= len(scene.prototypes))):
        raise InterchangeError(f"instances {t.path}: prototype indices must lie in [0, {len(scene.prototypes)})")
    if np.shape(t.to_world) not in ((1, n, 4, 4), (scene.frames, n, 4, 4)):
        raise InterchangeError(
            f"instances {t.path}: to_world has shape {np.shape(t.to_world)}, expected (1 or {scene.frames}, {n}, 4, 4)"
        )
    if any(np.any(scene.prototypes[p].emission > 0) for p in set(np.asarray(t.prototype).tolist())):
        raise InterchangeError(f"instances {t.path}: an emissive prototype cannot be instanced (copy it)")
    return {
        "path": t.path,
        "prototype": buf.add(f"instances{k}.prototype", t.prototype, "uint32"),
        "to_world": buf.add(f"instances{k}.to_world", t.to_world, "float64"),
    }


def scene_to_header(scene: Scene) -> tuple[dict, bytes]:
    buf = _BufferWriter()
    cam = scene.camera
    header: dict[str, Any] = {
        "format": FORMAT,
        "version": VERSION,
        "source": str(scene.source),
        "resolution": list(scene.resolution),
        "frames": scene.frames,
        "fps": scene.fps,
        "camera": {
            "path": cam.path,
            "tan_half_fov_y": cam.tan_half_fov_y,
            "near": cam.near,
            "far": cam.far,
            "to_world": buf.add("camera.to_world", cam.to_world, "float64"),
            **({} if cam.lens is None else {"lens": buf.add("camera.lens", cam.lens, "float64")}),
            **({"projection": "orthographic"} if cam.orthographic else {}),
        },
        "meshes": [],
        "lights": [],
        "vpl": None if scene.vpl is None else {"count": scene.vpl.count, "clamp": scene.vpl.clamp},
        "declared": scene.declared,
        "approximations": scene.approximations,
    }
    groups = light_groups(scene)
    for prefix, key, meshes in (("mesh", "meshes", scene.meshes), ("prototype", "prototypes", scene.prototypes)):
        if key == "prototypes" and not scene.instances:
            break  # optional (version 3): absent without instances
        header[key] = []
        for i, m in enumerate(meshes):
            links = {"light_links": mesh_mask(scene, m, groups)} if any(groups) else {}
            header[key].append(
                {
                    "path": m.path,
                    "positions": buf.add(f"{prefix}{i}.positions", m.positions, "float32"),
                    "indices": buf.add(f"{prefix}{i}.indices", m.indices, "uint32"),
                    "to_world": buf.add(f"{prefix}{i}.to_world", m.to_world, "float64"),
                    "albedo": [float(x) for x in m.albedo],
                    "emission": [float(x) for x in m.emission],
                    "left_handed": bool(m.left_handed),
                    **links,
                    **_albedo_fields(buf, i, m, len(scene.textures), prefix),
                }
            )
    if scene.instances:
        header["instances"] = [_instance_table(buf, k, t, scene) for k, t in enumerate(scene.instances)]
    header["deforming_meshes"] = _deforming_entries(buf, scene)
    header["textures"] = [_texture_entry(buf, k, t) for k, t in enumerate(scene.textures)]
    for i, l in enumerate(scene.lights):
        entry = {
            "path": l.path,
            "type": l.type,
            "radiance": [float(x) for x in l.radiance],
            "width": l.width,
            "height": l.height,
            "radius": l.radius,
            "angle_deg": l.angle_deg,
            "to_world": buf.add(f"light{i}.to_world", l.to_world, "float64"),
        }
        if l.shaping is not None:
            sh = l.shaping
            entry["shaping"] = {
                "cone_angle_deg": sh.cone_angle_deg,
                "cone_softness": sh.cone_softness,
                "focus": sh.focus,
                "focus_tint": [float(x) for x in sh.focus_tint],
            }
        if l.texture is not None:
            entry["texture"] = buf.add(f"light{i}.texture", l.texture, "float32")
        if l.radiance_frames is not None:
            entry["radiance_frames"] = buf.add(f"light{i}.radiance_frames", l.radiance_frames, "float64")
        if l.light_link is not None:
            entry["light_link"] = list(l.light_link)
        if l.shape_frames is not None:
            entry["shape_frames"] = buf.add(f"light{i}.shape_frames", l.shape_frames, "float64")
        header["lights"].append(entry)
    records = np.stack([emitter_records(scene, f) for f in range(scene.frames)])
    header["emitters"] = {
        "buffer": buf.add("emitters", records.reshape(scene.frames, -1, EMITTER_FLOATS), "float32"),
        "count": int(records.shape[1]),
        "record_floats": EMITTER_FLOATS,
    }
    texels = environment_table(scene)
    header["environment"] = {
        "buffer": buf.add("environment", texels, "float32"),
        "count": int(len(texels)),
        "texel_floats": TEXEL_FLOATS,
    }
    header["buffers"] = buf.table
    blob = b"".join(buf.chunks)
    digest = hashlib.sha256(json.dumps(_content(header), sort_keys=True).encode() + blob).hexdigest()
    header["scene_hash"] = digest
    return header, blob


def _content(header: dict) -> dict:
    """What the scene hash covers: the header less where the scene was read from (its file and its
    textures' files, whose texels are in the blob), so the same scene in another checkout or
    folder has the same hash and its renders are reused there."""
    kept = {k: v for k, v in header.items() if k != "source"}
    kept["textures"] = [{k: v for k, v in t.items() if k != "path"} for t in header.get("textures", [])]
    return kept


def write(scene: Scene, folder: str | Path) -> dict:
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    header, blob = scene_to_header(scene)
    (folder / "scene.bin").write_bytes(blob)
    (folder / "scene.json").write_text(json.dumps(header, indent=1))
    return header


def scene_hash(scene: Scene) -> str:
    return scene_to_header(scene)[0]["scene_hash"]


def _array(header: dict, blob: bytes, name: str) -> np.ndarray:
    try:
        entry = header["buffers"][name]
        dtype = DTYPES[entry["dtype"]]
        count = int(np.prod(entry["shape"], dtype=np.int64))
    except KeyError as e:
        raise InterchangeError(f"buffer {name!r}: missing or bad entry ({e})") from None
    end = entry["offset"] + entry["nbytes"]
    if entry["nbytes"] != count * np.dtype(dtype).itemsize or end > len(blob):
        raise InterchangeError(
            f"buffer {name!r}: {entry['nbytes']} bytes at {entry['offset']} "
            f"do not fit shape {entry['shape']} in a {len(blob)}-byte scene.bin"
        )
    return np.frombuffer(blob, dtype=dtype, count=count, offset=entry["offset"]).reshape(entry["shape"]).copy()


def read_header(folder: str | Path) -> dict:
    path = Path(folder) / "scene.json"
    try:
        header = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise InterchangeError(f"{path}: cannot read ({e})") from None
    if header.get("format") != FORMAT:
        raise InterchangeError(f"{path}: format is {header.get('format')!r}, expected {FORMAT!r}")
    if header.get("version") != VERSION:
        raise InterchangeError(f"{path}: version {header.get('version')!r}, this reader takes {VERSION}")
    return header


def read(folder: str | Path) -> Scene:
    folder = Path(folder)
    header = read_header(folder)
    blob = (folder / "scene.bin").read_bytes()
    c = header["camera"]
    lens = _array(header, blob, c["lens"]) if "lens" in c else None
    orthographic = c.get("projection", "perspective") == "orthographic"
    camera = Camera(
        c["path"], _array(header, blob, c["to_world"]), c["tan_half_fov_y"], c["near"], c["far"], lens, orthographic
    )
    optional = lambda name: None if name is None else _array(header, blob, name)  # noqa: E731
    mesh = lambda m: Mesh(  # noqa: E731
        m["path"],
        _array(header, blob, m["positions"]),
        _array(header, blob, m["indices"]),
        _array(header, blob, m["to_world"]),
        np.array(m["albedo"]),
        np.array(m["emission"]),
        m["left_handed"],
        optional(m.get("corner_albedo")),
        optional(m.get("uvs")),
        m.get("albedo_texture"),
        emission_texture=m.get("emission_texture"),
    )
    meshes = [mesh(m) for m in header["meshes"]]
    prototypes = [mesh(m) for m in header.get("prototypes", [])]
    instances = [
        Instances(t["path"], _array(header, blob, t["prototype"]).astype(np.int64), _array(header, blob, t["to_world"]))
        for t in header.get("instances", [])
    ]
    for d in header.get("deforming_meshes", []):
        index = d.get("mesh")
        if not isinstance(index, int) or not 0 <= index < len(meshes):
            raise InterchangeError(f"deforming_meshes: mesh {index!r} is not one of the {len(meshes)} meshes")
        points = _array(header, blob, d["points"])
        want = (header["frames"], len(meshes[index].positions), 3)
        if points.shape != want:
            raise InterchangeError(
                f"deforming_meshes: mesh {meshes[index].path} points {points.shape}, expected {want}"
            )
        meshes[index].points_per_frame = points
    textures = [
        Texture(t["path"], _array(header, blob, t["pixels"]), t["wrap_s"], t["wrap_t"])
        for t in header.get("textures", [])
    ]
    lights = [_light(header, blob, l) for l in header["lights"]]
    vpl = None if header["vpl"] is None else VplRequest(**header["vpl"])
    return Scene(
        header["source"],
        tuple(header["resolution"]),
        header["frames"],
        header["fps"],
        camera,
        meshes,
        lights,
        vpl,
        header.get("declared", {}),
        textures=textures,
        approximations=header.get("approximations", []),
        prototypes=prototypes,
        instances=instances,
    )


def _light(header: dict, blob: bytes, l: dict) -> Light:
    shaping = None
    if "shaping" in l:
        sh = l["shaping"]
        shaping = Shaping(sh["cone_angle_deg"], sh["cone_softness"], sh["focus"], np.array(sh["focus_tint"]))
    texture = _array(header, blob, l["texture"]) if "texture" in l else None
    return Light(
        l["path"],
        l["type"],
        _array(header, blob, l["to_world"]),
        np.array(l["radiance"]),
        l["width"],
        l["height"],
        l["radius"],
        l["angle_deg"],
        shaping,
        texture,
        _array(header, blob, l["radiance_frames"]) if "radiance_frames" in l else None,
        l.get("light_link"),
        _array(header, blob, l["shape_frames"]) if "shape_frames" in l else None,
    )


def read_emitters(folder: str | Path) -> np.ndarray:
    header = read_header(folder)
    blob = (Path(folder) / "scene.bin").read_bytes()
    return _array(header, blob, header["emitters"]["buffer"])
