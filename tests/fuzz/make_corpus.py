"""Seed corpus for the interchange fuzzer: each bundled scene as one fuzzer input
(4-byte header length, scene.json, scene.bin), as fuzz_interchange.cpp reads it, and one of them
with spatially varying albedo (corner colours, uvs, a texture), one with instance tables (a
static and a per-frame one), and one with a textured emitter and per-frame points
(deforming_meshes), so the fuzzer reaches those readers."""

from __future__ import annotations

import dataclasses
import json
import struct
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from core import interchange  # noqa: E402
from core.ir import Instances, Texture  # noqa: E402
from pipeline.scenes_index import bundled  # noqa: E402
from pipeline.usd.loader import load_scene  # noqa: E402


def pack(header: dict, blob: bytes) -> bytes:
    text = json.dumps(header).encode()
    return struct.pack("<I", len(text)) + text + blob


def unpack(data: bytes) -> tuple[bytes, bytes]:
    (n,) = struct.unpack("<I", data[:4])
    n = min(n, len(data) - 4)
    return data[4 : 4 + n], data[4 + n :]


def main(out: str) -> None:
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    for path in bundled():
        if path.stem == "many_lights":
            continue  # keep inputs small (the fuzzer's -max_len)
        header, blob = interchange.scene_to_header(load_scene(path, resolution=(8, 6)))
        (folder / f"{path.stem}.bin").write_bytes(pack(header, blob))
    scene = load_scene(bundled()[0], resolution=(8, 6))
    mesh = scene.meshes[0]
    t = len(mesh.indices)
    ramp = np.linspace(0, 1, t * 9, dtype=np.float32).reshape(t, 3, 3)
    scene.meshes[0] = dataclasses.replace(
        mesh,
        corner_albedo=ramp,
        uvs=ramp[..., :2] * 3 - 1,
        albedo_texture=0,
        emission=np.ones(3),
        emission_texture=0,
        points_per_frame=np.repeat(mesh.positions[None], scene.frames, 0),
    )
    scene.textures = [Texture("fuzz.png", np.full((2, 3, 3), 0.5, np.float32), "mirror", "black")]
    header, blob = interchange.scene_to_header(scene)
    (folder / "textured.bin").write_bytes(pack(header, blob))
    scene = load_scene(bundled()[0], resolution=(8, 6))
    proto = dataclasses.replace(
        scene.meshes[0], to_world=np.broadcast_to(np.eye(4), scene.meshes[0].to_world.shape).copy()
    )
    shifted = np.broadcast_to(np.eye(4), (scene.frames, 2, 4, 4)).copy()
    shifted[:, :, 0, 3] = np.arange(scene.frames)[:, None] * 0.1 + [0.0, 0.5]
    scene.prototypes = [proto]
    scene.instances = [
        Instances("/Fuzz/Still", np.zeros(3, np.int64), np.broadcast_to(np.eye(4), (1, 3, 4, 4)).copy()),
        Instances("/Fuzz/Moving", np.zeros(2, np.int64), shifted),
    ]
    header, blob = interchange.scene_to_header(scene)
    (folder / "instanced.bin").write_bytes(pack(header, blob))


if __name__ == "__main__":
    main(sys.argv[1])
