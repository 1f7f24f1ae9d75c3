"""Every bundled scene round-trips through the interchange exactly."""

import numpy as np
import pytest

from core import interchange
from core.emitters import emitter_records
from pipeline.scene_check import roundtrip_differences
from pipeline.scenes_index import bundled
from pipeline.usd_loader import load_scene


@pytest.mark.parametrize("path", bundled(), ids=lambda p: p.stem)
def test_bundled_scene_roundtrip(tmp_path, path):
    scene = load_scene(path)
    header = interchange.write(scene, tmp_path)
    back = interchange.read(tmp_path)
    assert roundtrip_differences(scene, back) == []
    for a, b in zip(scene.meshes, back.meshes):
        np.testing.assert_array_equal(a.positions, b.positions)
        np.testing.assert_array_equal(a.indices, b.indices)
        np.testing.assert_array_equal(a.to_world, b.to_world)
    np.testing.assert_array_equal(scene.camera.to_world, back.camera.to_world)
    emitters = interchange.read_emitters(tmp_path)
    assert emitters.shape[:2] == (scene.frames, header["emitters"]["count"])
    np.testing.assert_array_equal(emitters[0], emitter_records(scene, 0))
    assert interchange.scene_hash(back) == header["scene_hash"]


def test_roundtrip_differences_sees_a_change(tmp_path):
    scene = load_scene(bundled()[0])
    interchange.write(scene, tmp_path)
    back = interchange.read(tmp_path)
    back.meshes[0].positions[0, 0] += 1.0
    assert roundtrip_differences(scene, back) == [f"{scene.meshes[0].path}.positions"]
