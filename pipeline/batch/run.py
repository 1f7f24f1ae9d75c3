"""One batch, end to end: spec -> jobs -> executor -> store (+ metrics as jobs finish)."""

from __future__ import annotations

import dataclasses
import logging
import platform
from collections.abc import Callable
from pathlib import Path

from core import provenance
from pipeline import plan as plan_mod
from pipeline.analysis.cross_reference import lead_backends
from pipeline.store import Store

from . import job_files
from . import manifest as manifest_mod
from .evaluate import Evaluator
from .executor import Executor, LocalExecutor
from .jobs import expand
from .lock import results_lock
from .phases import Phases, render_seconds
from .sequential import stage_two
from .spec import Spec

log = logging.getLogger(__name__)


@dataclasses.dataclass
class BatchSummary:
    run_id: int
    counts: dict[str, int]
    problems: list[str]
    manifest: Path | None = None
    # What the run could not write or score (the manifest, a job's metrics): a failed run even
    # when every job rendered; each is also among `problems` and in the store's problems.
    write_failures: list[str] = dataclasses.field(default_factory=list)
    # Seconds a phase (pipeline/batch/phases.py): also in the manifest and the store.
    phases: dict[str, float] = dataclasses.field(default_factory=dict)
    # The workers that rendered side by side (the executor's; 1 where it does not say): the
    # phases' render split is summed over them.
    workers: int = 1


def run_folder(out_root: str | Path, run_id: int) -> Path:
    """Where a run's report and manifest go."""
    return Path(out_root) / "reports" / f"run-{run_id}"


def run_batch(
    spec: Spec,
    store_path: str | Path,
    out_root: str | Path,
    *,
    workers: int = 1,
    executor: Executor | None = None,
    progress: bool = True,
    reports_root: str | Path | None = None,
    wait: bool = True,
    **expand_kwargs,
) -> BatchSummary:
    """expand_kwargs go to jobs.expand (get_renderer, all_renderers, scene_info, scene_names).
    The manifest goes to run_folder(reports_root or out_root, run id). The run holds the results
    folder's lock (lock.results_lock) throughout: a second run on it waits, or with wait=False
    raises lock.ResultsFolderBusy."""
    with results_lock(out_root, wait=wait):
        job_files.clean_stale(Path(out_root) / "jobs")  # what a killed run left half-rendered
        return _run_locked(spec, store_path, out_root, workers, executor, progress, reports_root, expand_kwargs)


def flip_jobs(spec, jobs) -> Callable:
    """Which method jobs get HDR-FLIP: one image a (scene, backend, method, parameters) group,
    the lowest seed's, on the cross-reference backend (every backend when it is not in the run).
    HDR-FLIP tone-maps at every exposure the reference's range asks for (up to ~25): ~1.5 s a
    320x180 image, ~1500x RMSPE, which on every job was most of the default batch's time. FLIP
    is the figure of what a person sees; the statistical claims rest on RMSPE and the bias.
    A spec with `flip = false` scores none (a 1920x1080 image costs ~50 s)."""
    if not spec.flip:
        return lambda p: False
    backends = {p.job.backend for p in jobs}
    scored = lead_backends(spec.cross_reference, backends)
    lowest = {b: min(spec.seeds_for(b)) for b in backends}
    return lambda p: p.job.backend in scored and p.job.seed == lowest[p.job.backend]


class _Recorder:
    """What run_batch does with each outcome: the store at once, then the scoring (between chunks
    where the executor says when it is idle), and the sums the phase split needs."""

    def __init__(self, store, run_id: int, evaluator: Evaluator, phases: Phases, defer: bool):
        self.store, self.run_id, self.evaluator, self.phases, self.defer = store, run_id, evaluator, phases, defer
        self.counts = {"ok": 0, "failed": 0, "skipped": 0, "cached": 0}
        self.outcomes: list = []
        self.unscored: list = []
        self.render_s = self.job_s = self.recording_s = 0.0  # the workers' sums (phases.finish)

    def score_waiting(self, phase: str = "score (between chunks)") -> None:
        with self.phases.timing(phase):
            waiting, self.unscored = self.unscored, []
            self.evaluator.add_many(waiting)

    def __call__(self, o) -> None:
        p = o.planned
        # Recorded the moment it finishes: a kill after this line loses nothing of it.
        self.store.record_job(
            self.run_id,
            p.key,
            scene=p.scene.name,
            backend=p.job.backend,
            method=p.job.method,
            params=p.job.params,
            seed=p.job.seed,
            frames=p.job.frames,
            status=o.status,
            reason=o.reason,
            out=p.job.out,
            scene_hash=p.scene.scene_hash,
            backend_version=p.backend_version,
            cached=o.cached,
        )
        if o.status == "ok":
            self.store.record_timings(self.run_id, p.key, o.record)
            self.render_s += 0.0 if o.cached else render_seconds(o.record)
        self.job_s += o.seconds
        self.recording_s += o.recording_seconds
        self.outcomes.append(o)
        self.counts[o.status] += 1
        self.counts["cached"] += int(o.cached)
        if o.status == "failed":
            log.warning(
                "job failed: %s/%s/%s seed %s: %s", p.scene.name, p.job.backend, p.job.method, p.job.seed, o.reason
            )
        if self.defer:
            self.unscored.append(o)
        else:
            self.evaluator.add(o)

    def render(self, executor, jobs) -> None:
        with self.phases.timing("render"):
            for o in executor.map(jobs):
                self(o)
        self.score_waiting("score")


def _run_locked(spec, store_path, out_root, workers, executor, progress, reports_root, expand_kwargs) -> BatchSummary:
    phases = Phases()
    # The store first: one that cannot be opened, or whose schema this visreuse cannot use
    # (Store checks it), fails the run here, before a scene is loaded or a job rendered.
    with Store(store_path) as store:
        with phases.timing("plan"):
            jobs, problems = expand(spec, out_root, **expand_kwargs)
        get_renderer = expand_kwargs.get("get_renderer")
        executor = executor or LocalExecutor(workers, get_renderer=get_renderer, progress=progress)
        versions: dict[str, str | None] = {}
        for p in jobs:
            versions.setdefault(p.job.backend, p.backend_version)
        with phases.timing("plan"):
            run_id = store.start_run(
                spec.raw | {"_source": spec.source},
                versions,
                provenance.package_versions(),
                provenance.git_revision(),
                platform.node(),
            )
            for info in {p.scene.name: p.scene for p in jobs}.values():
                rendered = plan_mod.run_header(
                    info.plan_text, spec.frames or info.frames, spec.resolution or info.resolution
                )
                store.record_scene(run_id, info.name, info.path, info.scene_hash, info.animated, info.plan, rendered)
        evaluator = Evaluator(
            store, run_id, cross_reference=spec.cross_reference, flip_job=flip_jobs(spec, jobs), denoise=spec.denoise
        )
        # An executor that says when it is idle gets its outcomes scored then, not beside a render.
        recorder = _Recorder(store, run_id, evaluator, phases, defer=hasattr(executor, "on_idle"))
        if recorder.defer:
            executor.on_idle = recorder.score_waiting
        recorder.render(executor, jobs)
        if spec.sequential_seeds:  # a second stage for the verdicts the first left undecided
            with phases.timing("stage two"):
                more = stage_two(
                    spec,
                    jobs,
                    store,
                    run_id,
                    lambda seeds: expand(
                        dataclasses.replace(spec, seeds=seeds, seeds_by_backend={}), out_root, **expand_kwargs
                    )[0],
                )
            recorder.render(executor, more)
        with phases.timing("score"):
            evaluator.finish()
        n_workers = max(1, int(getattr(executor, "workers", 1) or 1))
        problems += evaluator.notes + evaluator.errors
        write_failures = list(evaluator.errors)
        for text in problems:
            store.record_problem(run_id, text)
        timed = None
        try:  # a manifest that cannot be written is a problem of the run, not a lost batch
            with phases.timing("manifest"):
                built = manifest_mod.build(run_id, spec, recorder.outcomes, versions)
            timed = phases.finish(recorder.render_s, recorder.job_s, recorder.recording_s, n_workers)
            manifest = manifest_mod.write(built | {"phases": timed}, run_folder(reports_root or out_root, run_id))
            store.set_manifest(run_id, manifest)
        except Exception as e:
            manifest = None
            store.record_problem(run_id, f"manifest not written: {type(e).__name__}: {e}")
            problems.append(f"manifest not written: {type(e).__name__}: {e}")
            write_failures.append(problems[-1])
        timed = timed or phases.finish(recorder.render_s, recorder.job_s, recorder.recording_s, n_workers)
        store.record_phases(run_id, timed)
        store.finish_run(run_id)
    return BatchSummary(run_id, recorder.counts, problems, manifest, write_failures, timed, n_workers)
