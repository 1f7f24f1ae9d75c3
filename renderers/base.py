"""The plugin interface every renderer backend implements (docs/architecture.md "Plugin interface")."""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path

from core.params import parse_sets, pixel_params, validate_method


@dataclass
class Job:
    """One render: a pure function of these fields (the batch runner hashes them)."""

    scene: str  # path of the .usda
    backend: str
    method: str
    out: str  # output folder
    params: dict = field(default_factory=dict)  # validated by core.params.parse_sets
    seed: int = 0
    frames: int | None = None  # None: the scene's frame range
    spp: int = 256  # the reference's samples per pixel
    resolution: tuple[int, int] | None = None  # None: the scene's UsdRender.Settings
    # The scene's interchange folder (core.interchange), written once per batch and shared by its
    # jobs: what a backend renders (`scene` only names it). None only until the pipeline attaches
    # one (pipeline/job_scene.py); a backend refuses a job without it. Not part of the job's
    # identity (the interchange is content-addressed by the scene hash the batch key holds).
    interchange: str | None = None

    def to_json(self) -> dict:
        return asdict(self)


@dataclass
class RenderResult:
    out: Path
    frames: list[Path]  # frame_0000.exr, ...
    record: dict  # render.json

    @classmethod
    def load(cls, out: str | Path) -> RenderResult:
        out = Path(out)
        record = json.loads((out / "render.json").read_text())
        return cls(out, [out / f for f in record["frame_files"]], record)


# Every scene feature core.features can name: light types, UsdLux shaping, spatially
# varying albedo, emissive meshes, instant radiosity, motion. A backend that renders all of them
# declares this set; one that lacks some declares less, and the batch skips those scenes for it.
SCENE_FEATURES = frozenset(
    {
        "rect",
        "disk",
        "sphere",
        "distant",
        "point",
        "dome",
        "shaping",
        "varying_albedo",
        "emissive_mesh",
        "vpl",
        "light_linking",
        "animation",
        "camera_motion",
    }
)


class RenderError(RuntimeError):
    """A render that failed; the message says which job and why."""


class Renderer:
    """Base class of a backend plugin. Subclasses set the class attributes and implement render."""

    name: str = ""
    methods: tuple[str, ...] = ()
    features: frozenset[str] = frozenset()  # scene features it can render (see pipeline.plan)
    # PointInstancer tables (Scene.instances): "instanced" (one acceleration structure per
    # prototype, placed per instance) or "copies" (expanded on load; the same image, recorded).
    instancing: str = "copies"

    def version(self) -> str:
        raise NotImplementedError

    def availability(self) -> tuple[bool, str]:
        """(True, "") when it can render here, else (False, the reason)."""
        raise NotImplementedError

    def render(self, job: Job) -> RenderResult:
        raise NotImplementedError

    def render_many(self, jobs: list[Job]) -> Iterator[tuple[Job, RenderResult | Exception]]:
        """Several jobs of one scene in one go, each result (or its exception) yielded as it is
        done, so one failure fails one job. A backend overrides this to pay its set-up (process
        start, scene upload, JIT) once for all of them; this default renders them one by one."""
        for job in jobs:
            try:
                yield job, self.render(job)
            except Exception as e:  # noqa: BLE001 - reported per job by the caller
                yield job, e

    def checked_params(self, job: Job) -> dict:
        """The checks every backend makes before it renders; returns the job's full parameters,
        screen-space ones in pixels of the job's width (core.params.pixel_params)."""
        ok, why = self.availability()
        if not ok:
            raise RenderError(f"{self.name}: unavailable: {why}")
        validate_method(job.method)
        params = parse_sets(job.params)
        if job.spp < 1:
            raise RenderError(f"{self.name}: spp must be >= 1, got {job.spp}")
        return pixel_params(params, render_width(job))


def scene_folder(job: Job) -> Path:
    """The job's interchange folder; a job without one is refused by name (backends never read
    USD: the pipeline loads a scene once and attaches its interchange, pipeline/job_scene.py)."""
    if not job.interchange:
        raise RenderError(
            f"{job.backend} {job.method} on {job.scene}: the job carries no scene interchange "
            "(attach one with pipeline.job_scene.attach_interchange(job))"
        )
    return Path(job.interchange)


def render_width(job: Job) -> int:
    """The width the job renders at: its own resolution, else its interchange's."""
    if job.resolution is not None:
        return int(job.resolution[0])
    from core.interchange import read_header

    return int(read_header(scene_folder(job))["resolution"][0])
