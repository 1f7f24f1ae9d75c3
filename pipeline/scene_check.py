"""`scenes check`: load, validate, plan, and round-trip a scene through the interchange."""

from __future__ import annotations

import tempfile
from dataclasses import fields

import numpy as np

from core import interchange
from core.ir import Scene, SceneError

from .plan import make_plan
from .usd.loader import load_scene


def roundtrip_differences(scene: Scene, back: Scene) -> list[str]:
    """Names of IR values that did not survive write -> read (empty when exact)."""
    diffs = []

    def same(a, b) -> bool:
        if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
            return np.shape(a) == np.shape(b) and np.array_equal(np.asarray(a), np.asarray(b))
        return a == b

    for f in ("source", "resolution", "frames", "fps", "vpl", "declared"):
        if not same(
            getattr(scene, f) if f != "resolution" else tuple(scene.resolution),
            getattr(back, f) if f != "resolution" else tuple(back.resolution),
        ):
            diffs.append(f)
    for cam_field in fields(scene.camera):
        if not same(getattr(scene.camera, cam_field.name), getattr(back.camera, cam_field.name)):
            diffs.append(f"camera.{cam_field.name}")
    for kind in ("meshes", "lights", "textures", "prototypes", "instances"):
        mine, theirs = getattr(scene, kind), getattr(back, kind)
        if len(mine) != len(theirs):
            diffs.append(f"{kind} (count {len(mine)} != {len(theirs)})")
            continue
        for a, b in zip(mine, theirs):
            diffs += [f"{a.path}.{f.name}" for f in fields(a) if not same(getattr(a, f.name), getattr(b, f.name))]
    return diffs


def check_scene(path, strict: bool = False) -> Scene:
    """Raises SceneError on anything wrong (under strict: on any approximation too); returns the
    loaded scene."""
    scene = load_scene(path, strict=strict)
    make_plan(scene)  # validates the scene's declaration
    with tempfile.TemporaryDirectory(prefix="visreuse-check-") as tmp:
        interchange.write(scene, tmp)
        diffs = roundtrip_differences(scene, interchange.read(tmp))
    if diffs:
        raise SceneError(str(path), None, f"interchange round-trip changed: {', '.join(diffs[:8])}")
    return scene
