"""The `mitsuba` backend: the methods of docs/spec.md in Dr.Jit on Mitsuba 3 (llvm_ad_rgb), and
`reference` from Mitsuba's own `direct` integrator: an independent reference (README.md)."""

from __future__ import annotations

import functools
import json
import os
import time
from pathlib import Path

import numpy as np

from core.ir import Scene
from core.method_table import resolved_params
from core.params import METHODS

from ..base import SCENE_FEATURES, Job, Renderer, RenderError, RenderResult, scene_folder
from ..source_digest import source_digest, source_files

# Scene features (core.features) this backend renders. "vpl": instant radiosity as the
# Embree backend (instant_radiosity.py); the reference adds the VPLs' share as an exact sum over
# the VPLs in this project's own evaluation (README.md, "Instant radiosity").
FEATURES = SCENE_FEATURES
UNSUPPORTED: dict[str, str] = {}
REFERENCE_VPL = (
    "scene lights: Mitsuba's direct integrator; VPLs: this project's exact sum over every VPL "
    "(emitters.py's clamped geometry term, Mitsuba ray_test visibility), not Mitsuba's: Mitsuba "
    "has no point emitter with a cosine lobe and a clamp on the receiver-dependent geometry term"
)
REFERENCE_SHAPED = (
    "UsdLux.ShapingAPI lights: Mitsuba's spot has another falloff (a linear ramp, "
    "no focus or tint), so their share of the reference is this backend's own light "
    "sampling with Mitsuba's shadow rays (own_reference.py)"
)
VERSION = "0.1.0"
# The sources that decide this backend's pixels, digested into version() and so into the batch's cache
# keys: the backend itself (renderers/mitsuba/*.py), the job and parameter checks it renders through
# (renderers/base.py), the method table, and all of core/. The backend reads the scene (interchange, ir,
# instances), the emitter and environment tables, the albedo lookup and the EXR writer from core/, whose
# modules import one another (emitters -> emission_texture, emitter_shaping, rec709): a hand-picked list
# would miss a transitive change and reuse stale renders, while the core modules that decide no pixel
# (extras, features, provenance) cost only a re-render when they change. Not renderers/resampling.py (the
# scalar statement for the test vectors, not imported here) nor pipeline/ (the scene the batch loads is in
# the key as its hash).
PIXEL_SOURCES = ("renderers/mitsuba/*.py", "renderers/base.py", "core/*.py", "core/method_table.json")
SOURCE_ROOT = Path(__file__).resolve().parents[2]


@functools.cache
def pixel_sources_digest(root: Path) -> str:
    """The digest of PIXEL_SOURCES under `root`, computed once per process: version() is asked for every
    job, and the modules a process has imported do not change under it."""
    return source_digest(root, source_files(root, PIXEL_SOURCES))


def scene_problems(scene: Scene, method: str) -> list[str]:
    """Why this backend cannot render `scene` with `method` exactly (empty: it can)."""
    from core.features import features

    out = [f"{f}: {UNSUPPORTED.get(f, 'not supported')}" for f in sorted(features(scene) - FEATURES)]
    if method == "reference":
        cones = [l.path for l in scene.lights if l.type == "distant" and l.angle_deg > 0]
        if cones:
            out.append(
                "distant light with angle > 0 (" + ", ".join(cones) + "): Mitsuba has no emitter "
                "uniform in a cone of directions, so its reference cannot express it exactly"
            )
    return out


class MitsubaRenderer(Renderer):
    name = "mitsuba"
    methods = METHODS
    features = FEATURES
    instancing = "copies"  # expanded in Python on load (core.instances.expand_instances)

    def _env(self):
        from .env import load

        return load()

    def variant(self) -> str:
        try:
            return self._env()[2]
        except Exception:  # noqa: BLE001
            return "unavailable"

    def version(self) -> str:
        try:
            mi, dr, variant, _ = self._env()
        except Exception as e:  # noqa: BLE001
            return f"unavailable ({e})"
        digest = pixel_sources_digest(SOURCE_ROOT)
        return f"{VERSION}+src.{digest} (Mitsuba {mi.__version__}, Dr.Jit {dr.__version__}, {variant})"

    def availability(self) -> tuple[bool, str]:
        from core.extras import missing

        absent = missing("mitsuba") or missing("drjit")
        if absent:
            return False, absent
        try:
            _, _, variant, why = self._env()
        except Exception as e:  # noqa: BLE001
            return False, f"mitsuba does not import: {e}"
        if variant != "llvm_ad_rgb":
            return False, f"{why}: the wavefront methods need llvm_ad_rgb"
        return True, ""

    supports_raw_ray_baseline = True  # render(raw_ray_baseline=True): scene.ray_test on the frame's shadow-ray count

    def render(self, job: Job, raw_ray_baseline: bool = False, session: Session | None = None) -> RenderResult:
        """raw_ray_baseline: each method frame's timings also get `raw_ray_ms`, the frame's
        shadow-ray count traced bare on its geometry scene (benchmarks). session: what earlier
        jobs of render_many already built (the scene, its geometry scenes and emitter tables)."""
        from core.provenance import git_revision

        session = session if session is not None else Session()
        params = self.checked_params(job)
        scene, resources = session.scene(job)
        problems = scene_problems(scene, job.method)
        if problems:
            raise RenderError(f"{self.name} {job.method} on {job.scene}: unsupported: " + "; ".join(problems))
        out = Path(job.out)
        out.mkdir(parents=True, exist_ok=True)
        frames = job.frames if job.frames is not None else scene.frames
        W, H = scene.resolution
        variant = self._env()[2]
        attrs = {
            "backend": "mitsuba",
            "method": job.method,
            "seed": str(job.seed),
            "params": json.dumps({k: str(v) for k, v in params.items()}),
        }
        record = {
            "backend": "mitsuba",
            "backend_version": self.version(),
            "variant": variant,
            "method": job.method,
            "params": params,
            "seed": job.seed,
            "spp": job.spp if job.method == "reference" else 1,
            "frames": frames,
            "resolution": [W, H],
            "threads": os.cpu_count(),
            "frame_files": [],
            "timings": [],
            "resolved": resolved_params(job.method, params),
        }
        try:
            if job.method == "reference":
                reference_frames(scene, job, frames, out, attrs, record)
            else:
                method_frames(
                    scene, resources, job, params, frames, out, attrs, record, raw_ray_baseline, session.warmed
                )
        except (ValueError, RuntimeError) as e:
            raise RenderError(f"{self.name} {job.method} on {job.scene}: {e}") from e
        record.update(
            job=job.to_json(),
            scene=str(job.scene),
            git_revision=git_revision(),
            scene_hash=session.scene_hash(job),
            approximations=scene.approximations + _instancing_notes(session.loaded_scene(job)),
        )
        (out / "render.json").write_text(json.dumps(record, indent=1))
        return RenderResult(out, [out / f for f in record["frame_files"]], record)

    def render_many(self, jobs: list[Job]):
        """Jobs of one scene (any methods, seeds, params) in this process: Mitsuba and Dr.Jit are
        set up once, the scene is read once, its geometry scenes (BVHs) and emitter tables are
        built once, and each kernel is compiled once (frame, seed and counts are opaque). Each
        job's result or exception is yielded as it is done: one failure fails one job."""
        session = Session()
        for job in jobs:
            try:
                yield job, self.render(job, session=session)
            except Exception as e:  # noqa: BLE001 - reported per job by the caller
                yield job, e


def _instancing_notes(scene: Scene) -> list[dict]:
    from core.instances import copies_note, scene_tables

    note = copies_note("mitsuba", scene_tables(scene))
    return [note] if note else []


class Session:
    """Scenes and their SceneResources by (scene file or interchange, resolution), and the
    kernels warmed up, kept across the jobs of one render_many call."""

    def __init__(self):
        self.scenes: dict = {}
        self.loaded: dict = {}
        self.hashes: dict = {}
        self.warmed: set = set()  # the kernel shapes (warmup.kernel_shape) this process has compiled

    def scene(self, job: Job):
        key = self._key(job)
        if key not in self.scenes:
            from core.instances import expand_instances

            from .passes import SceneResources

            loaded = load_job_scene(job)
            # Mitsuba renders instance tables as copies (recorded in render.json): the same image.
            scene = expand_instances(loaded)
            self.scenes[key] = (scene, SceneResources(scene))
            self.loaded[key] = loaded
        return self.scenes[key]

    def loaded_scene(self, job: Job) -> Scene:
        """The job's scene as loaded (instance tables not expanded): what its hash and notes name."""
        return self.loaded[self._key(job)]

    def scene_hash(self, job: Job) -> str:
        """The loaded scene's hash, computed once per scene (~9 ms a 320x180 petit_coin job)."""
        from core.interchange import scene_hash

        key = self._key(job)
        if key not in self.hashes:
            self.hashes[key] = scene_hash(self.loaded[key])
        return self.hashes[key]

    @staticmethod
    def _key(job: Job) -> tuple:
        return (job.interchange or job.scene, tuple(job.resolution) if job.resolution else None)


def load_job_scene(job: Job) -> Scene:
    """The job's scene, read from the interchange folder the pipeline attached to it."""
    import dataclasses

    from core import interchange

    scene = interchange.read(scene_folder(job))
    if job.resolution is not None and tuple(job.resolution) != tuple(scene.resolution):
        scene = dataclasses.replace(scene, resolution=tuple(job.resolution))
    return scene


def reference_frames(scene: Scene, job: Job, frames: int, out: Path, attrs: dict, record: dict) -> None:
    from core.exr import aux_images, write_exr

    from .passes import primary_aux
    from .reference import render_reference

    W, H = scene.resolution
    aux: dict[int, dict] = {}  # scene frame -> its albedo and normal planes
    for f in range(frames):
        t0 = time.perf_counter()
        rgb, var, samples, conflicts, vpl, allocation = render_reference(
            scene, min(f, scene.frames - 1), job.spp, job.seed, f
        )
        ms = (time.perf_counter() - t0) * 1e3
        name = f"frame_{f:04d}.exr"
        z = np.zeros((H, W), np.float32)
        sf = min(f, scene.frames - 1)
        if sf not in aux:
            aux[sf] = aux_images(*primary_aux(scene, sf))
        write_exr(out / name, rgb, var, {"vbar": z, "W": z, "M": z, **aux[sf]}, dict(attrs, frame=str(f)))
        record["frame_files"].append(name)
        record["timings"].append(
            {
                "frame": f,
                "ms": {"reference": ms, "total": ms},
                "rays": {"reference": samples + vpl["shadow_rays"]},
                "shadow_rays": samples + vpl["shadow_rays"],
                "rays_per_pixel": (samples + vpl["shadow_rays"]) / (W * H),
                "light_path_rays": vpl["light_path_rays"],
                "vpls": vpl["count"],
                "light_conflicts": conflicts,
                "samples_per_lighting_scene": allocation,
            }
        )
    if scene.vpl is not None:
        record["reference_vpl"] = REFERENCE_VPL
    shaped = [l.path for l in scene.lights if l.shaping is not None]
    if shaped:
        record["reference_own_sampling"] = {"lights": shaped, "why": REFERENCE_SHAPED}


def method_frames(
    scene: Scene,
    resources,
    job: Job,
    params: dict,
    frames: int,
    out: Path,
    attrs: dict,
    record: dict,
    raw_ray_baseline: bool,
    warmed: set,
) -> None:
    """The job's frames into `out` and `record`, after a warm-up (warmup.py) unless `warmed`
    (the kernel shapes this process has compiled) holds the job's."""
    from .passes import FrameLoop
    from .warmup import compiled_kernels, finish, kernel_shape, warm

    W, H = scene.resolution

    def frame_loop():
        loop = FrameLoop(scene, job.method, params, job.seed, resources)
        loop.raw_ray_baseline = raw_ray_baseline
        return loop

    shape = kernel_shape(job, params, raw_ray_baseline)
    warmup = warm(frame_loop().render_frame, frames, shape in warmed)
    warmed.add(shape)
    loop = frame_loop()
    with compiled_kernels() as built:
        for f in range(frames):
            _method_frame(loop, f, out, attrs, record, W, H)
    record["warmup"] = finish(warmup, record["timings"])
    record["kernels_compiled_in_frames"] = built["count"]


def _method_frame(loop, f: int, out: Path, attrs: dict, record: dict, W: int, H: int) -> None:
    from core.exr import aux_images, write_exr

    img, ms, rays = loop.render_frame(f)
    ms = dict(ms)
    ms["total"] = sum(ms.values())
    name = f"frame_{f:04d}.exr"
    write_exr(
        out / name,
        img["rgb"],
        None,
        {"vbar": img["vbar"], "W": img["W"], "M": img["M"], **aux_images(img["albedo"], img["normal"])},
        dict(attrs, frame=str(f)),
    )
    total = int(sum(rays.values()))
    record["frame_files"].append(name)
    timing = {
        "frame": f,
        "ms": ms,
        "rays": rays,
        "shadow_rays": total,
        "rays_per_pixel": total / (W * H),
        "light_path_rays": loop.light_path_rays,
    }
    if loop.raw_ray_ms is not None:
        timing["raw_ray_ms"] = loop.raw_ray_ms
    record["timings"].append(timing)
