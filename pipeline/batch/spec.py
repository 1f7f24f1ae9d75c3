"""The batch spec (TOML): what to run. `load(path or None)`; None is default_spec.toml.

Keys: scenes ("all" | [ids or paths]), backends ("available" | [names]), methods ("plan" |
[ids]), seeds [ints], frames (int, absent = the scene's), resolution ([w, h], absent = the
scene's), [reference] spp and seed, [params] key = value for every job, [sweep] key = [values]
(cartesian product over every method job), [sweeps.NAME] key = [values] plus optional
methods = [...] (an extra product for those methods only), [seeds_by_backend] name = [ints]
(that backend's seeds in place of `seeds`), [sequential] seeds = [ints] plus optional
backends = [...] (a second stage: those seeds for the verdict groups the first stage left
undecided; pipeline/batch/sequential.py), cross_reference = backend name (whose reference
every other backend's images are compared with; default "embree"), [methods_by_scene]
scene = [ids] (that scene's methods in place of `methods`), flip (false: no HDR-FLIP scored or
mapped, ~50 s a 1920x1080 image; default true), [denoise] enabled, frames, backends (method
jobs' frames denoised and scored again as `denoised.*`: pipeline/denoise/settings.py).
"""

from __future__ import annotations

import dataclasses
import itertools
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from core.params import METHODS, ParameterError, parse_sets
from pipeline.analysis import cross_reference as cross_reference_mod
from pipeline.denoise import settings as denoise_settings

DEFAULT_SPEC = Path(__file__).with_name("default_spec.toml")


class SpecError(ValueError):
    pass


@dataclass
class Sweep:
    name: str
    values: dict[str, list]  # key -> values
    methods: tuple[str, ...] | None  # None: every method
    backends: tuple[str, ...] | None = None  # None: every backend

    def points(self) -> list[dict]:
        keys = sorted(self.values)
        return [dict(zip(keys, combo)) for combo in itertools.product(*(self.values[k] for k in keys))]


@dataclass
class Spec:
    scenes: str | list[str] = "all"
    backends: str | list[str] = "available"
    methods: str | list[str] = "plan"
    seeds: list[int] = field(default_factory=lambda: [0])
    frames: int | None = None
    resolution: tuple[int, int] | None = None
    reference_spp: int = 256
    reference_spp_by_backend: dict[str, int] = field(default_factory=dict)  # [reference] spp_by_backend
    reference_seed: int = 1000
    params: dict = field(default_factory=dict)
    sweeps: list[Sweep] = field(default_factory=list)
    cross_reference: str = "embree"  # the backend whose reference the others are held to
    seeds_by_backend: dict[str, list[int]] = field(default_factory=dict)
    methods_by_scene: dict[str, list[str]] = field(default_factory=dict)  # scene id -> its methods
    flip: bool = True  # false: no HDR-FLIP (run.flip_jobs, the report's maps)
    sequential_seeds: list[int] = field(default_factory=list)  # empty: one stage
    sequential_backends: list[str] | None = None  # None: every backend
    # [denoise]: method jobs' frames denoised and scored again (pipeline/denoise/settings.py)
    denoise: denoise_settings.DenoiseSettings = field(default_factory=denoise_settings.DenoiseSettings)
    source: str = "<default>"
    raw: dict = field(default_factory=dict)

    def seeds_for(self, backend: str) -> list[int]:
        return self.seeds_by_backend.get(backend, self.seeds)

    def reference_spp_for(self, backend: str) -> int:
        return self.reference_spp_by_backend.get(backend, self.reference_spp)

    def with_seed_offset(self, offset: int) -> Spec:
        """The same batch with every method seed moved by `offset` (both stages, every backend):
        a replicate whose verdicts should carry the same marks. The reference seed stays, so
        the references (and their cache) are shared with the first run."""
        if offset == 0:
            return self
        move = lambda seeds: [s + offset for s in seeds]  # noqa: E731
        return dataclasses.replace(
            self,
            seeds=move(self.seeds),
            seeds_by_backend={b: move(v) for b, v in self.seeds_by_backend.items()},
            sequential_seeds=move(self.sequential_seeds),
        )

    def param_sets(self, method: str, backend: str | None = None) -> list[dict]:
        """The validated, full parameter dicts a method runs with (on `backend`: without the
        sweeps restricted to other backends; duplicates removed)."""
        sets = []
        applicable = [
            s
            for s in self.sweeps
            if (s.methods is None or method in s.methods)
            and (backend is None or s.backends is None or backend in s.backends)
        ]
        base = [s for s in applicable if s.name == ""] or [Sweep("", {}, None)]
        extra = [s for s in applicable if s.name != ""]
        for sweep in base + extra:
            for point in sweep.points():
                sets.append(parse_sets({**self.params, **point}))
        unique = []
        for s in sets:
            if s not in unique:
                unique.append(s)
        return unique


def _list_or_word(raw: dict, key: str, word: str, default):
    value = raw.get(key, default)
    if isinstance(value, str):
        if value != word:
            raise SpecError(f"{key} = {value!r}: expected {word!r} or a list")
        return value
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise SpecError(f"{key}: expected {word!r} or a list of strings")
    return value


def parse(raw: dict, source: str = "<string>") -> Spec:
    known = {
        "scenes",
        "backends",
        "methods",
        "seeds",
        "frames",
        "resolution",
        "reference",
        "params",
        "sweep",
        "sweeps",
        "name",
        "description",
        "seeds_by_backend",
        "sequential",
        "cross_reference",
        "methods_by_scene",
        "flip",
        "denoise",
    }
    unknown = set(raw) - known
    if unknown:
        raise SpecError(f"{source}: unknown keys {', '.join(sorted(unknown))}")
    methods = _list_or_word(raw, "methods", "plan", "plan")
    if isinstance(methods, list):
        bad = [m for m in methods if m not in METHODS]
        if bad:
            raise SpecError(f"{source}: unknown methods {bad}; methods: {', '.join(METHODS)}")
    by_scene = raw.get("methods_by_scene", {})
    if not isinstance(by_scene, dict) or not all(
        isinstance(v, list) and v and all(isinstance(m, str) for m in v) for v in by_scene.values()
    ):
        raise SpecError(f"{source}: methods_by_scene: expected scene = [methods] (non-empty lists of method ids)")
    bad = sorted({m for v in by_scene.values() for m in v if m not in METHODS})
    if bad:
        raise SpecError(f"{source}: methods_by_scene: unknown methods {bad}; methods: {', '.join(METHODS)}")
    listed_scenes = raw.get("scenes", "all")
    if isinstance(listed_scenes, list):
        stray = sorted(set(by_scene) - {Path(n).stem for n in listed_scenes})
        if stray:
            raise SpecError(f"{source}: methods_by_scene: scenes {stray} are not among scenes")
    flip = raw.get("flip", True)
    if not isinstance(flip, bool):
        raise SpecError(f"{source}: flip must be true or false")
    try:
        denoise = denoise_settings.parse(raw.get("denoise", {}), source)
    except denoise_settings.DenoiseSpecError as e:
        raise SpecError(str(e)) from None
    seeds = raw.get("seeds", [0])
    if not isinstance(seeds, list) or not seeds or not all(isinstance(s, int) for s in seeds):
        raise SpecError(f"{source}: seeds must be a non-empty list of integers")
    by_backend = raw.get("seeds_by_backend", {})
    if not isinstance(by_backend, dict) or not all(
        isinstance(v, list) and v and all(isinstance(s, int) for s in v) for v in by_backend.values()
    ):
        raise SpecError(f"{source}: seeds_by_backend: expected backend = [seeds] (non-empty lists of integers)")
    sequential = raw.get("sequential", {})
    stage_two = sequential.get("seeds", [])
    if not isinstance(stage_two, list) or not all(isinstance(s, int) for s in stage_two):
        raise SpecError(f"{source}: sequential.seeds must be a list of integers")
    unknown_seq = set(sequential) - {"seeds", "backends"}
    if unknown_seq:
        raise SpecError(f"{source}: sequential: unknown keys {', '.join(sorted(unknown_seq))}")
    resolution = raw.get("resolution")
    if resolution is not None:
        if len(resolution) != 2 or not all(isinstance(v, int) and v > 0 for v in resolution):
            raise SpecError(f"{source}: resolution must be [width, height]")
        resolution = tuple(resolution)
    frames = raw.get("frames")
    if frames is not None and (not isinstance(frames, int) or frames < 1):
        raise SpecError(f"{source}: frames must be an integer >= 1")
    reference = raw.get("reference", {})
    unknown_ref = set(reference) - {"spp", "seed", "spp_by_backend"}
    if unknown_ref:
        raise SpecError(f"{source}: reference: unknown keys {', '.join(sorted(unknown_ref))}")
    spp_by_backend = reference.get("spp_by_backend", {})
    if not isinstance(spp_by_backend, dict) or not all(
        isinstance(v, int) and not isinstance(v, bool) and v >= 1 for v in spp_by_backend.values()
    ):
        raise SpecError(f"{source}: reference.spp_by_backend: expected backend = spp (integers >= 1)")
    cross_reference = raw.get("cross_reference", cross_reference_mod.DEFAULT)
    if not isinstance(cross_reference, str) or not cross_reference:
        raise SpecError(f"{source}: cross_reference must be a backend name")
    sweeps = []
    if raw.get("sweep"):
        sweeps.append(_sweep("", raw["sweep"], source))
    for name, table in raw.get("sweeps", {}).items():
        sweeps.append(_sweep(name, table, source))
    spec = Spec(
        scenes=_list_or_word(raw, "scenes", "all", "all"),
        backends=_list_or_word(raw, "backends", "available", "available"),
        methods=methods,
        seeds=list(seeds),
        frames=frames,
        resolution=resolution,
        reference_spp=int(reference.get("spp", 256)),
        reference_spp_by_backend=dict(spp_by_backend),
        reference_seed=int(reference.get("seed", 1000)),
        params=dict(raw.get("params", {})),
        sweeps=sweeps,
        seeds_by_backend=dict(by_backend),
        sequential_seeds=list(stage_two),
        sequential_backends=sequential.get("backends"),
        cross_reference=cross_reference,
        methods_by_scene={k: list(v) for k, v in by_scene.items()},
        flip=flip,
        denoise=denoise,
        source=source,
        raw=raw,
    )
    try:  # fail on a bad parameter now, not in the middle of a batch
        listed = set(methods) if isinstance(methods, list) else set(METHODS)
        for m in sorted(listed | {m for v in by_scene.values() for m in v}):
            spec.param_sets(m)
    except ParameterError as e:
        raise SpecError(f"{source}: {e}") from None
    return spec


def _sweep(name: str, table: dict, source: str) -> Sweep:
    table = dict(table)
    methods = table.pop("methods", None)
    backends = table.pop("backends", None)
    if backends is not None and (not isinstance(backends, list) or not all(isinstance(b, str) for b in backends)):
        raise SpecError(f"{source}: sweep {name or '[sweep]'} backends: expected a list of backend names")
    for k, v in table.items():
        if not isinstance(v, list) or not v:
            raise SpecError(f"{source}: sweep {name or '[sweep]'} key {k}: expected a non-empty list")
    return Sweep(
        name, table, tuple(methods) if methods is not None else None, tuple(backends) if backends is not None else None
    )


def loads(text: str, source: str = "<string>") -> Spec:
    try:
        return parse(tomllib.loads(text), source)
    except tomllib.TOMLDecodeError as e:
        raise SpecError(f"{source}: {e}") from None


def load(path: str | Path | None = None) -> Spec:
    path = Path(path) if path else DEFAULT_SPEC
    try:
        text = path.read_text()
    except OSError as e:
        raise SpecError(f"{path}: cannot read ({e.strerror})") from None
    return loads(text, "<default spec>" if path == DEFAULT_SPEC else str(path))
