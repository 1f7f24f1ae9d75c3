"""What the batch needs to know about a scene, read once per scene: its IR hash (the cache
key: it changes when any layer the stage composes changes, which a .usda file hash would miss),
frame range, resolution, and the effect plan's methods, metrics and features.

The loader and plan live in pipeline.usd.loader / pipeline.plan / pipeline.scenes_index; this
module only adapts them, so batch tests can hand in a SceneInfo without USD.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path


@dataclass
class SceneInfo:
    name: str  # the id shown in reports
    path: str  # the .usda
    scene_hash: str
    frames: int
    resolution: tuple[int, int]
    animated: bool = False
    methods: list[str] = field(default_factory=list)  # what the plan asks for
    metrics: list[str] = field(default_factory=list)  # e.g. "colour_leak", "temporal_delay"
    features: list[str] = field(default_factory=list)  # scene features a backend must support
    plan: dict = field(default_factory=dict)  # Plan.to_dict(), for the report
    plan_text: str = ""  # Plan.format()


def _ids(items) -> list[str]:
    """Plan lists may hold ids or records ({"id"/"name"/"method": ..., "run": bool})."""
    out = []
    for item in items or []:
        if isinstance(item, str):
            out.append(item)
        elif isinstance(item, dict):
            if item.get("run", True) is False or item.get("skip") or item.get("skipped"):
                continue
            for k in ("id", "method", "name", "metric", "feature", "pass"):
                if k in item:
                    out.append(str(item[k]))
                    break
    return out


def bundled_scenes() -> list[str]:
    from pipeline import scenes_index

    return [str(s) for s in scenes_index.bundled()]


def resolve_scene(name: str) -> str:
    if name.endswith(".usda") or name.endswith(".usd") or Path(name).exists():
        return str(Path(name))
    from pipeline import scenes_index

    return str(scenes_index.resolve(name))


def load_scene_info(name: str, strict: bool = False) -> SceneInfo:
    """strict: a scene with any approximation is refused (SceneError), as `--strict` asks."""
    from core import interchange
    from pipeline import plan as plan_mod
    from pipeline.usd import loader as usd_loader

    path = resolve_scene(name)
    scene = usd_loader.load_scene(path, strict=strict)
    plan = plan_mod.make_plan(scene)
    d = plan.to_dict()
    feats = (
        sorted(plan_mod.features(scene))
        if hasattr(plan_mod, "features")
        else _ids(d.get("features") or d.get("summary", {}).get("features"))
    )
    return SceneInfo(
        name=Path(path).stem,
        path=path,
        scene_hash=interchange.scene_hash(scene),
        frames=int(scene.frames),
        resolution=(scene.resolution[0], scene.resolution[1]),
        animated=bool(scene.animated or scene.camera_animated),
        methods=_ids(d.get("methods")),
        metrics=_ids(d.get("metrics")),
        features=feats,
        plan=d,
        plan_text=plan.format(),
    )
