"""Every bundled scene round-trips through the interchange exactly."""

import numpy as np
import pytest

from core import interchange
from core.emitters import emitter_records
from pipeline.scene_check import roundtrip_differences
from pipeline.scenes_index import bundled
from pipeline.usd.loader import load_scene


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


def test_the_scene_hash_is_the_content_not_where_it_was_read_from(tmp_path):
    """The batch keys renders by the scene hash: the same scene in another checkout (a copy of
    the bundled folder, textures and all) has the same hash, so its renders are reused there; a
    changed scene does not."""
    import shutil

    copy = tmp_path / "elsewhere"
    shutil.copytree(bundled()[0].parent, copy)
    for name in ("shader_ball", "cornell"):
        here, there = load_scene(bundled_path(name)), load_scene(copy / f"{name}.usda")
        assert str(here.source) != str(there.source)
        assert interchange.scene_hash(here) == interchange.scene_hash(there), name
    moved = load_scene(copy / "cornell.usda")
    moved.meshes[0].positions[0, 0] += 1e-3
    assert interchange.scene_hash(moved) != interchange.scene_hash(load_scene(bundled_path("cornell")))


def bundled_path(name: str):
    return next(p for p in bundled() if p.stem == name)
