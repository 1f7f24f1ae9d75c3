"""The effect plan: which passes, methods and metrics a scene calls for, and why not the others.

Content rules (docs/architecture.md "Data flow" 2), then the scene's own declaration in
customLayerData["visreuse"] ("methods", "metrics": restrict to these; "skip": {name: reason}).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from core.features import features
from core.ir import Scene, SceneError
from core.method_table import methods
from core.params import METHODS

CHROMATICITY_THRESHOLD = 0.02  # rg-chromaticity distance that makes two emitters "distinct"
# The method table's `plan` column: every scene, or only where lights differ in colour.
ALWAYS_METHODS = tuple(m.id for m in methods().values() if m.plan == "always")
COLOUR_METHODS = tuple(m.id for m in methods().values() if m.plan == "colour")
ALWAYS_METRICS = ("rmspe", "bias_variance", "flip", "time", "rays_per_pixel")
METRICS = ALWAYS_METRICS + ("colour_leak", "temporal_delay")
PASSES = ("primary_hits", "direct_lighting", "environment_importance", "motion_vectors", "instant_radiosity")


@dataclass
class Item:
    name: str
    reason: str


@dataclass
class Skipped:
    kind: str  # "pass", "method" or "metric"
    name: str
    reason: str


@dataclass
class Plan:
    scene: str
    passes: list[Item] = field(default_factory=list)
    methods: list[Item] = field(default_factory=list)
    metrics: list[Item] = field(default_factory=list)
    skipped: list[Skipped] = field(default_factory=list)
    summary: dict = field(default_factory=dict)
    approximations: list[dict] = field(default_factory=list)  # Scene.approximations

    def names(self, kind: str) -> list[str]:
        return [i.name for i in getattr(self, kind)]

    def to_dict(self) -> dict:
        return asdict(self)

    def format(self) -> str:
        s = self.summary
        lines = [
            f"effect plan for {self.scene}",
            f"  as authored: {s['frames']} frame(s) at {s['resolution'][0]}x{s['resolution'][1]}, "
            f"{s['lights']} light(s) {s['light_types']}, {s['emissive_meshes']} emissive mesh(es) "
            f"({s['emissive_triangles']} triangles), features: {', '.join(s['features']) or 'none'}",
        ]
        for kind in ("passes", "methods", "metrics"):
            lines.append(f"{kind}:")
            lines += [f"  + {i.name:28s} {i.reason}" for i in getattr(self, kind)]
        if self.skipped:
            lines.append("skipped:")
            lines += [f"  - {k.kind + ' ' + k.name:28s} {k.reason}" for k in self.skipped]
        if self.approximations:
            from .approximations import format_all

            lines.append("approximated (the scene as loaded differs from the stage):")
            lines += [f"  ~ {line}" for line in format_all(self.approximations)]
        return "\n".join(lines)


def run_header(plan_text: str, frames: int, resolution: tuple[int, int]) -> str:
    """Plan.format's text with its first line saying what a batch renders of the scene (the
    spec's frames and resolution, which replace the scene's own: the second line keeps those)."""
    if not plan_text:  # a scene recorded without its plan (batch tests' own SceneInfo)
        return plan_text
    head, newline, rest = plan_text.partition("\n")
    return f"{head}: this run renders {frames} frame(s) at {resolution[0]}x{resolution[1]}{newline}{rest}"


def _light_colour(light) -> np.ndarray:
    """A light's emitted colour: a textured dome's is its radiance times the texture's mean."""
    if light.texture is None:
        return np.asarray(light.radiance, dtype=np.float64)
    return np.asarray(light.radiance) * light.texture.reshape(-1, 3).mean(axis=0)


def _mesh_colour(scene: Scene, mesh) -> np.ndarray:
    """An emissive mesh's emitted colour: a textured emitter's is its emission times the mean texel."""
    if mesh.emission_texture is None:
        return np.asarray(mesh.emission, dtype=np.float64)
    return np.asarray(mesh.emission) * scene.textures[mesh.emission_texture].pixels.reshape(-1, 3).mean(axis=0)


def emitter_chromaticities(scene: Scene) -> list[tuple[str, np.ndarray]]:
    """rg chromaticity of every emitter with nonzero power (UsdLux lights, emissive meshes) and,
    in a scene with instant radiosity, of the VPLs they can deposit: a VPL's flux is its light's
    colour times the albedo of the surface it lands on, so a white light in a room with a red
    wall makes red VPLs beside white ones: colour leak (the talk's colour-leak figure is on such
    a VPL scene). Distant lights deposit no VPLs (docs/methods.md)."""
    out = []
    colours = [(l.path, _light_colour(l)) for l in scene.lights] + [
        (m.path, _mesh_colour(scene, m)) for m in scene.meshes
    ]
    if scene.vpl is not None:
        # Distinct colours only (many lights share one, many meshes one albedo): the pairs stay few.
        sources = _distinct(
            [(l.path, l.radiance) for l in scene.lights if l.type != "distant"]
            + [(m.path, _mesh_colour(scene, m)) for m in scene.meshes]
        )
        albedos = _distinct([(m.path, m.albedo) for m in scene.shaded_meshes])  # prototypes too
        colours += [(f"{path} via {mesh}", rgb * albedo) for path, rgb in sources for mesh, albedo in albedos]
    for path, rgb in colours:
        rgb = np.asarray(rgb, dtype=np.float64)
        total = rgb.sum()
        if total > 0:
            out.append((path, rgb[:2] / total))
    return out


def _distinct(named: list[tuple[str, np.ndarray]]) -> list[tuple[str, np.ndarray]]:
    """The first (name, rgb) of each distinct nonzero rgb."""
    seen: dict[tuple, tuple[str, np.ndarray]] = {}
    for name, rgb in named:
        rgb = np.asarray(rgb, np.float64)
        if rgb.sum() > 0:
            seen.setdefault(tuple(np.round(rgb, 9)), (name, rgb))
    return list(seen.values())


def distinct_chromaticity(scene: Scene) -> tuple[str, str] | None:
    """Two emitters whose rg chromaticities are more than the threshold apart, or None."""
    chroma = emitter_chromaticities(scene)
    if len(chroma) < 2:
        return None
    arr = np.array([c for _, c in chroma])
    # many emitters share a colour: compare the distinct colours only, each against all
    _, first = np.unique(np.round(arr, 9), axis=0, return_index=True)
    for i in first:
        far = np.nonzero(np.linalg.norm(arr[first] - arr[i], axis=1) > CHROMATICITY_THRESHOLD)[0]
        if len(far):
            return chroma[i][0], chroma[first[far[0]]][0]
    return None


def make_plan(scene: Scene) -> Plan:
    plan = Plan(scene=str(scene.source))
    declared = scene.declared or {}
    moving = scene.animated or scene.camera_animated
    pair = distinct_chromaticity(scene)

    want: dict[str, dict[str, str | None]] = {"pass": {}, "method": {}, "metric": {}}
    # None as the value means "skipped", with the reason in `why`
    why: dict[tuple[str, str], str] = {}

    def run(kind, name, reason):
        want[kind][name] = reason

    def skip(kind, name, reason):
        want[kind][name] = None
        why[kind, name] = reason

    run("pass", "primary_hits", "every method shades the primary hit (G-buffer)")
    run("pass", "direct_lighting", "ReSTIR direct lighting from the scene's emitters")
    if moving:
        what = "camera" if not scene.animated else "meshes/lights"
        if any(m.deforming for m in scene.meshes):
            what += " (deforming meshes: moving occluders)"
        run("pass", "motion_vectors", f"animated {what}: temporal reuse reprojects")
        run("metric", "temporal_delay", f"animated {what}: shadows can lag behind the reference")
    else:
        reason: str | None = "static: no animated mesh, light or camera"
        skip("pass", "motion_vectors", reason)
        skip("metric", "temporal_delay", reason)
    domes = [l.path for l in scene.lights if l.type == "dome"]
    if domes:
        run(
            "pass",
            "environment_importance",
            f"dome light(s) {', '.join(domes)}: directions drawn "
            "from the texel alias table (core/environment.py), the dome seen on camera misses",
        )
    else:
        skip("pass", "environment_importance", "no DomeLight")
    if scene.vpl is not None:
        run(
            "pass",
            "instant_radiosity",
            f"customLayerData.visreuse.vpl: {scene.vpl.count} VPLs, clamp {scene.vpl.clamp}",
        )
    else:
        skip("pass", "instant_radiosity", "no VPL request in customLayerData.visreuse.vpl")

    for m in ALWAYS_METHODS:
        run("method", m, "ground truth for the metrics" if m == "reference" else "every scene")
    if pair:
        reason = f"lights of distinct chromaticity ({pair[0]}, {pair[1]})"
        for m in COLOUR_METHODS:
            run("method", m, reason)
        run("metric", "colour_leak", reason)
    else:
        reason = "all lights share one chromaticity: no colour leak to measure"
        for m in COLOUR_METHODS:
            skip("method", m, reason)
        skip("metric", "colour_leak", reason)
    for m in ALWAYS_METRICS:
        run("metric", m, "every scene")

    _apply_declaration(scene, declared, want, why)

    for kind, attr in (("pass", "passes"), ("method", "methods"), ("metric", "metrics")):
        order = {"pass": PASSES, "method": METHODS, "metric": METRICS}[kind]
        for name in sorted(want[kind], key=order.index):
            reason = want[kind][name]
            if reason is None:
                plan.skipped.append(Skipped(kind, name, why[kind, name]))
            else:
                getattr(plan, attr).append(Item(name, reason))
    plan.summary = _summary(scene)
    plan.approximations = [dict(a) for a in scene.approximations]
    return plan


def _apply_declaration(scene: Scene, declared: dict, want: dict, why: dict) -> None:
    known = {"method": METHODS, "metric": METRICS, "pass": PASSES}
    for key, kind in (("methods", "method"), ("metrics", "metric")):
        if key not in declared:
            continue
        listed = declared[key]
        if isinstance(listed, str) or not isinstance(listed, list):
            raise SceneError(scene.source, f"customLayerData.visreuse.{key}", "must be a list of names")
        unknown = [n for n in listed if n not in known[kind]]
        if unknown:
            raise SceneError(
                scene.source,
                f"customLayerData.visreuse.{key}",
                f"unknown {kind}(s) {unknown}; known: {', '.join(known[kind])}",
            )
        for name in list(want[kind]):
            if name not in listed and want[kind][name] is not None:
                want[kind][name] = None
                why[kind, name] = "not declared by the scene"
    skips = declared.get("skip", {})
    if not isinstance(skips, dict):
        raise SceneError(scene.source, "customLayerData.visreuse.skip", "must be a dictionary {name: reason}")
    for name, reason in skips.items():
        kinds = [k for k in known if name in known[k]]
        if not kinds:
            raise SceneError(scene.source, "customLayerData.visreuse.skip", f"unknown pass, method or metric {name!r}")
        for kind in kinds:
            if want[kind].get(name) is not None:
                want[kind][name] = None
                why[kind, name] = f"skipped by the scene: {reason}"


def _summary(scene: Scene) -> dict:
    types: dict[str, int] = {}
    for light in scene.lights:
        types[light.type] = types.get(light.type, 0) + 1
    emissive = scene.emissive_meshes
    return {
        "frames": scene.frames,
        "fps": scene.fps,
        "resolution": list(scene.resolution),
        "lights": len(scene.lights),
        "light_types": dict(sorted(types.items())),
        "emissive_meshes": len(emissive),
        "emissive_triangles": int(sum(len(m.indices) for m in emissive)),
        "animated": scene.animated,
        "camera_animated": scene.camera_animated,
        "vpl": None if scene.vpl is None else asdict(scene.vpl),
        "features": sorted(features(scene)),
        "purpose": scene.declared.get("purpose", ""),
    }
