"""Expand a spec into content-addressed jobs.

key = sha256 of the canonical JSON of (scene hash, backend, backend version, method, full
params, seed, frames, resolution, and spp for references only: a method job ignores spp, so a
new reference spp must not invalidate every method render). A job's output is
OUT/jobs/<key[:16]>/; a complete one is reused (see `is_complete`, job_files.verify), which is
also what makes a killed run resume where it stopped.
"""

from __future__ import annotations

import hashlib
import json
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from core.params import parse_sets
from renderers.base import Job, Renderer

from .scenes import SceneInfo, bundled_scenes, load_scene_info
from .spec import Spec


@dataclass
class PlannedJob:
    job: Job
    key: str
    scene: SceneInfo
    backend_version: str | None
    reference_key: str | None = None  # None: this is a reference
    skip: str | None = None  # why it cannot run, decided before running

    @property
    def is_reference(self) -> bool:
        return self.job.method == "reference"

    @property
    def group(self) -> tuple:
        """Jobs that differ only in seed: the samples of the bias/variance split."""
        return (self.scene.name, self.job.backend, self.job.method, json.dumps(self.job.params, sort_keys=True))


# What a job's parameters mean. 2: screen-space lengths are pixels at 1920 wide, scaled with the
# render's width (core/params.py), so a result rendered under 1's plain pixels is not reused.
KEY_SEMANTICS = 2


def job_key(scene_hash: str, job: Job, backend_version: str | None) -> str:
    content = {
        "semantics": KEY_SEMANTICS,
        "scene_hash": scene_hash,
        "backend": job.backend,
        "backend_version": backend_version,
        "method": job.method,
        "params": job.params,
        "seed": job.seed,
        "frames": job.frames,
        "resolution": list(job.resolution) if job.resolution else None,
        "spp": job.spp if job.method == "reference" else None,
    }
    return hashlib.sha256(json.dumps(content, sort_keys=True).encode()).hexdigest()


def job_dir(out_root: str | Path, key: str) -> Path:
    return Path(out_root) / "jobs" / key[:16]


def is_complete(out: str | Path, key: str) -> bool:
    """A finished render of this very job whose files match what was rendered (job_files.verify)."""
    from .job_files import verify

    return verify(out, key) is None


def clear_partial(out: str | Path) -> None:
    """Remove a job's folder, so the next render of it starts clean."""
    out = Path(out)
    if out.exists():
        shutil.rmtree(out)


def _backends(spec: Spec, get_renderer, all_renderers) -> list[tuple[str, Renderer | None, str | None]]:
    """(name, renderer or None, reason it cannot run or None)."""
    if spec.backends == "available":
        found = [(n, r) for n, r in all_renderers().items()]
        return [(n, r, None) for n, r in found if r.availability()[0]]
    out: list[tuple[str, Renderer | None, str | None]] = []
    for name in spec.backends:
        try:
            r = get_renderer(name)
        except KeyError as e:
            out.append((name, None, str(e.args[0] if e.args else e)))
            continue
        ok, why = r.availability()
        out.append((name, r, None if ok else f"backend {name} unavailable: {why}"))
    return out


def expand(
    spec: Spec,
    out_root: str | Path = "results",
    *,
    get_renderer: Callable | None = None,
    all_renderers: Callable | None = None,
    scene_info: Callable[[str], SceneInfo] = load_scene_info,
    scene_names: Callable[[], list[str]] = bundled_scenes,
) -> tuple[list[PlannedJob], list[str]]:
    """-> (jobs, references first; problems: scenes that could not be loaded)."""
    from renderers import registry

    from .executor import skip_reason

    get_renderer = get_renderer or registry.get
    all_renderers = all_renderers or registry.renderers
    names = scene_names() if spec.scenes == "all" else list(spec.scenes)
    problems, infos = [], []
    for name in names:
        try:
            infos.append(scene_info(name))
        except Exception as e:  # one bad scene is reported, the others run
            problems.append(f"scene {name}: {e}")
    backends = _backends(spec, get_renderer, all_renderers)
    refs, methods_jobs = [], []
    for info in infos:
        frames = spec.frames or info.frames
        w, h = spec.resolution or info.resolution
        resolution = (w, h)
        methods = info.methods if spec.methods == "plan" else list(spec.methods)
        methods = spec.methods_by_scene.get(info.name, methods)
        methods = [m for m in methods if m != "reference"]
        for backend, renderer, unusable in backends:
            version = renderer.version() if renderer is not None and unusable is None else None

            def planned(method, params, seed, spp, ref_key=None):
                # A static scene's reference is the same integral every frame: render it once.
                job_frames = 1 if method == "reference" and not info.animated else frames
                job = Job(
                    scene=info.path,
                    backend=backend,
                    method=method,
                    out="",
                    params=params,
                    seed=seed,
                    frames=job_frames,
                    spp=spp,
                    resolution=resolution,
                )
                key = job_key(info.scene_hash, job, version)
                job.out = str(job_dir(out_root, key))
                p = PlannedJob(job, key, info, version, ref_key)
                p.skip = unusable or skip_reason(renderer, p)
                return p

            spp = spec.reference_spp_for(backend)
            ref = planned("reference", parse_sets({}), spec.reference_seed, spp)
            refs.append(ref)
            sets = {m: spec.param_sets(m, backend) for m in methods}
            for method, params, seed in seed_major(methods, sets, spec.seeds_for(backend)):
                methods_jobs.append(planned(method, params, seed, spp, ref.key))
    return refs + methods_jobs, problems


def seed_major(methods: list[str], param_sets: dict[str, list[dict]], seeds: list[int]) -> list[tuple[str, dict, int]]:
    """(method, params, seed) in the order a backend renders them: for each seed, for each
    parameter set, every method that runs it, the method order rotated by one each seed. The
    jobs a time ratio compares (two methods, one seed and parameter set) are then adjacent, so
    a drift of the machine over the batch falls on both alike, and no method is always first
    after a change of parameters or seed (where a cache is cold): the order effect averages out
    over the seeds. A method-major order put the whole drift between one method's jobs and the
    other's (time ratios of 1.10 and 0.81 in two runs of the same code)."""
    order: list[dict] = []
    for m in methods:
        for params in param_sets[m]:
            if params not in order:
                order.append(params)
    out = []
    for i, seed in enumerate(seeds):
        turn = i % len(methods) if methods else 0
        rotated = methods[turn:] + methods[:turn]
        for params in order:
            out += [(m, params, seed) for m in rotated if params in param_sets[m]]
    return out
