"""`scenes check`: load, validate, plan, and round-trip a scene through the interchange."""

from __future__ import annotations

import tempfile
from dataclasses import fields, is_dataclass

import numpy as np

from core import interchange
from core.ir import Scene, SceneError

from .plan import make_plan
from .usd.loader import load_scene


def same_value(a, b) -> bool:
    """Exact equality of IR values: arrays by shape and elements, dataclasses field by field
    (an ir.Shaping holds an array, so `==` on it would ask numpy for one truth value)."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.shape(a) == np.shape(b) and np.array_equal(np.asarray(a), np.asarray(b))
    if is_dataclass(a) or is_dataclass(b):
        return type(a) is type(b) and all(same_value(getattr(a, f.name), getattr(b, f.name)) for f in fields(a))
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(same_value(x, y) for x, y in zip(a, b))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same_value(a[k], b[k]) for k in a)
    return bool(a == b)


def roundtrip_differences(scene: Scene, back: Scene) -> list[str]:
    """Names of IR values that did not survive write -> read (empty when exact)."""
    diffs = [
        f for f in ("source", "frames", "fps", "vpl", "declared") if not same_value(getattr(scene, f), getattr(back, f))
    ]
    if tuple(scene.resolution) != tuple(back.resolution):
        diffs.append("resolution")
    for cam_field in fields(scene.camera):
        if not same_value(getattr(scene.camera, cam_field.name), getattr(back.camera, cam_field.name)):
            diffs.append(f"camera.{cam_field.name}")
    for kind in ("meshes", "lights", "textures", "prototypes", "instances"):
        mine, theirs = getattr(scene, kind), getattr(back, kind)
        if len(mine) != len(theirs):
            diffs.append(f"{kind} (count {len(mine)} != {len(theirs)})")
            continue
        for a, b in zip(mine, theirs):
            diffs += [f"{a.path}.{f.name}" for f in fields(a) if not same_value(getattr(a, f.name), getattr(b, f.name))]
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
