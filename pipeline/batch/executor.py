"""Run planned jobs and yield their outcomes as they finish.

`Executor.map(jobs)` is the whole interface: LocalExecutor (a process pool; workers=1 by
default since the native backends are multithreaded themselves) is here; a Dask executor is
another class with the same `map`. Jobs go to workers in chunks of one scene, backend and
resolution (`chunks`), so a backend pays its set-up (binary start, scene read, device) once for
many jobs (Renderer.render_many); each outcome comes back the moment its job is recorded, while
nothing renders beside the recording (a native binary's list is paced: renderers/native.py). A
worker is a process of its own, so a backend that crashes the interpreter takes down one chunk,
whose unfinished jobs are then rerun each alone: only the job that kills its worker fails.
Workers are spawned, not forked: a fork of a parent that already runs OpenImageIO's (or any
library's) threads can deadlock.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import json
import multiprocessing
import os
import queue as queue_mod
import shutil
import time
import traceback
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from . import frame_transfer, interchanges, job_files
from .jobs import PlannedJob

_CONTEXT = multiprocessing.get_context("spawn")
CHUNK_JOBS = 24  # a scene's method jobs on one backend in the default batch: one chunk


@dataclass
class Outcome:
    planned: PlannedJob
    status: str  # ok | failed | skipped
    reason: str = ""
    record: dict = field(default_factory=dict)  # render.json
    cached: bool = False
    seconds: float = 0.0  # the worker's time on it: its share of the chunk's start-up, render, recording
    recording_seconds: float = 0.0  # of which recording it (or verifying a reused one): job_files
    # Its frames (core.exr.Frame) as recording or verifying read them back, so the scoring does
    # not decode the same files again; None where not carried (run_chunk's keep_frames) and once
    # the scoring is done with them; on the way from a worker, a frame_transfer.SharedFrames.
    frames: Any = None


class Executor(Protocol):
    def map(self, jobs: Iterable[PlannedJob]) -> Iterator[Outcome]: ...


def skip_reason(renderer, planned: PlannedJob) -> str | None:
    """Why this backend cannot do this job (a skip, never a failure), or None."""
    if renderer is None:
        return f"backend {planned.job.backend} not installed"
    if planned.job.method not in renderer.methods:
        return f"backend {renderer.name or planned.job.backend} does not implement {planned.job.method}"
    missing = [f for f in planned.scene.features if f not in renderer.features]
    if missing:
        return f"backend {renderer.name or planned.job.backend} lacks scene features: {', '.join(missing)}"
    return None


def chunks(jobs: list[PlannedJob], size: int = CHUNK_JOBS) -> list[list[PlannedJob]]:
    """Jobs grouped by (scene, backend, resolution) in their first appearance's order, each
    group cut into chunks of at most `size`, a cut moved back to where the seed changes when
    one is in the chunk: expand's seed-major order puts the jobs a time ratio compares (one
    seed's methods) next to each other, and a cut between them would render them in two
    processes. References form chunks of their own, so with the order expand gives (references
    first) every reference is done before its method jobs."""
    groups: dict[tuple, list[PlannedJob]] = {}
    for p in jobs:
        j = p.job
        groups.setdefault((p.is_reference, j.scene, j.backend, tuple(j.resolution or ())), []).append(p)
    out = []
    for g in groups.values():
        start = 0
        while start < len(g):
            end = min(start + size, len(g))
            if end < len(g):
                seed_start = next((i for i in range(end, start, -1) if g[i].job.seed != g[i - 1].job.seed), None)
                end = seed_start if seed_start is not None else end
            out.append(g[start:end])
            start = end
    return out


def _failure(e: BaseException) -> str:
    reason = f"{type(e).__name__}: {e}".strip()
    last = traceback.extract_tb(e.__traceback__)[-1:] if e.__traceback__ else []
    if last:
        reason += f" (at {last[0].filename}:{last[0].lineno})"
    return reason


_RENDERERS: dict[tuple, object] = {}


def _renderer(get_renderer: Callable, name: str):
    """One plugin instance per backend in a worker process, so its probes (binary --version,
    Vulkan device listing: ~1 s each on lavapipe) are paid once per worker, not once per chunk.
    Keyed by the VISREUSE_* environment too, which can point a plugin at another binary."""
    key = (name, get_renderer, tuple(sorted((k, v) for k, v in os.environ.items() if k.startswith("VISREUSE_"))))
    if key not in _RENDERERS:
        _RENDERERS[key] = get_renderer(name)
    return _RENDERERS[key]


def _scenes_root(job) -> Path:
    return Path(job.out).parent.parent / "scenes"  # job.out is OUT/jobs/<key16>


def _installed(p: PlannedJob, result, staged: Path, start: float, keep_frames: bool) -> Outcome:
    """Record a staged render's files and move it into place: only then is it a finished job."""
    final = Path(p.job.out)
    if isinstance(result, Exception):
        shutil.rmtree(staged, ignore_errors=True)
        return Outcome(p, "failed", reason=_failure(result), seconds=time.perf_counter() - start)
    recording = time.perf_counter()
    try:
        record = result.record
        record["job"] = p.job.to_json()  # where it lives, not where it was rendered
        (staged / "render.json").write_text(json.dumps(record, indent=1))
        _, frames = job_files.record(staged, p.key)
        job_files.install(staged, final)
    except Exception as e:  # noqa: BLE001 - a full disk, a missing frame: this job fails
        shutil.rmtree(staged, ignore_errors=True)
        return Outcome(p, "failed", reason=_failure(e), seconds=time.perf_counter() - start)
    end = time.perf_counter()
    return Outcome(
        p,
        "ok",
        record=record,
        seconds=end - start,
        recording_seconds=end - recording,
        frames=frames if keep_frames else None,
    )


def run_chunk(
    chunk: list[PlannedJob],
    get_renderer: Callable,
    report: Callable[[Outcome], None] | None = None,
    keep_frames: bool = False,
) -> list[Outcome]:
    """Render the jobs of one scene and backend (in a worker): a verified finished job is reused,
    the others go to the backend's render_many together, each into a staging folder moved into
    place when it is recorded. Any exception becomes that job's failed outcome. keep_frames: the
    ok outcomes carry the frames their recording or verification decoded (Outcome.frames), for
    a scorer on the same machine (~6 MB a 320x180 job of 4 frames travel back with it)."""
    outcomes: list[Outcome] = []

    def emit(o: Outcome) -> None:
        outcomes.append(o)
        if report:
            report(o)

    todo = []
    for p in chunk:
        start = time.perf_counter()
        problem, result, frames = job_files.verified(p.job.out, p.key)
        if problem is None and result is not None:
            took = time.perf_counter() - start
            emit(
                Outcome(
                    p,
                    "ok",
                    record=result.record,
                    cached=True,
                    seconds=took,
                    recording_seconds=took,
                    frames=frames if keep_frames else None,
                )
            )
        else:
            todo.append(p)
    if not todo:
        return outcomes
    start = time.perf_counter()
    try:
        renderer = _renderer(get_renderer, todo[0].job.backend)
        first = todo[0]
        folder = interchanges.ensure(
            _scenes_root(first.job), first.job.scene, first.job.resolution, first.scene.scene_hash
        )
    except Exception as e:  # noqa: BLE001 - no backend or no scene: every job of it fails
        for p in todo:
            emit(Outcome(p, "failed", reason=_failure(e)))
        return outcomes
    by_out: dict[str, PlannedJob] = {}
    jobs = []
    for p in todo:
        job = dataclasses.replace(p.job, out=str(job_files.staging_folder(p.job.out)), interchange=str(folder))
        by_out[job.out] = p
        jobs.append(job)
    try:
        for job, result in renderer.render_many(jobs):
            emit(_installed(by_out.pop(job.out), result, Path(job.out), start, keep_frames))
            start = time.perf_counter()
    except Exception as e:  # noqa: BLE001 - a backend that broke off: the rest fail
        for where, p in by_out.items():
            shutil.rmtree(where, ignore_errors=True)
            emit(Outcome(p, "failed", reason=_failure(e)))
    return outcomes


def run_job(planned: PlannedJob, get_renderer: Callable) -> Outcome:
    """Render one job (in a worker): run_chunk of one."""
    return run_chunk([planned], get_renderer)[0]


def _progress(total: int, enabled: bool):
    # A tqdm bar on a terminal, plain log lines elsewhere (pipeline/console.py).
    from pipeline.console import progress

    return progress(total, "render", "job", enabled)


_REPORTS = None  # the worker's end of the queue its outcomes travel back on (set by _worker_init)


def _worker_init(reports) -> None:
    global _REPORTS
    _REPORTS = reports


def _send(o: Outcome) -> None:
    """In a worker: one outcome back to the batch, its frames in a shared block (frame_transfer)."""
    assert _REPORTS is not None  # the pool's initializer (_worker_init) set it
    _REPORTS.put(dataclasses.replace(o, frames=frame_transfer.share(o.frames)) if o.frames else o)
    o.frames = None  # sent: the chunk's outcomes need not hold them in the worker


def _run_reported(chunk: list[PlannedJob], get_renderer: Callable) -> list[str]:
    """In a worker: run a chunk, each outcome sent back as it ends; returns the jobs' keys."""
    outcomes = run_chunk(chunk, get_renderer, _send, keep_frames=True)
    return [o.planned.key for o in outcomes]


class LocalExecutor:
    def __init__(
        self,
        workers: int = 1,
        get_renderer: Callable | None = None,
        progress: bool = True,
        chunk_jobs: int = CHUNK_JOBS,
    ):
        from renderers import registry

        # Called whenever no chunk is rendering (before the next starts): run_batch scores there,
        # so its scoring never shares the cores with a render whose timings it reports.
        self.on_idle: Callable[[], None] | None = None
        self.workers = max(1, workers)
        self.get_renderer = get_renderer or registry.get
        self.progress = progress
        self.chunk_jobs = max(1, chunk_jobs)

    def map(self, jobs: Iterable[PlannedJob]) -> Iterator[Outcome]:
        jobs = list(jobs)
        bar = _progress(len(jobs), self.progress)
        try:
            runnable = []
            for p in jobs:
                if p.skip:
                    yield Outcome(p, "skipped", reason=p.skip)
                    bar and bar.update()
                else:
                    runnable.append(p)
            for outcome in self._run(runnable):
                if bar:
                    bar.set_postfix_str(
                        f"{outcome.planned.scene.name}/{outcome.planned.job.method} {outcome.status}", refresh=False
                    )
                    bar.update()
                yield outcome
        finally:
            bar and bar.close()

    def _run(self, jobs: list[PlannedJob]) -> Iterator[Outcome]:
        # References come first (expand orders them so) and at most `workers` chunks are in
        # flight: with one worker each method job finds its reference done and is scored at
        # once. When a worker dies (segfault, OOM kill) the suspects are its chunk's jobs not yet
        # reported: they are rerun each alone, so only the job that kills its worker is failed.
        queue = chunks(jobs, self.chunk_jobs)
        while queue:
            suspects: list[PlannedJob] = []
            reports = _CONTEXT.Queue()
            with cf.ProcessPoolExecutor(
                max_workers=self.workers, mp_context=_CONTEXT, initializer=_worker_init, initargs=(reports,)
            ) as pool:
                flight: dict[cf.Future, dict[str, PlannedJob]] = {}
                while (queue or flight) and not suspects:
                    while queue and len(flight) < self.workers:
                        if not flight and self.on_idle:
                            self.on_idle()
                        chunk = queue.pop(0)
                        flight[pool.submit(_run_reported, chunk, self.get_renderer)] = {p.key: p for p in chunk}
                    yield from self._next(reports, flight)
                    for fut in [f for f in flight if f.done()]:
                        yield from self._ended(fut, reports, flight, suspects)
                    if suspects:  # the pool is unusable: every chunk still in flight is suspect
                        yield from self._reported(reports, flight, block=False)
                        for left in flight.values():
                            suspects += left.values()
            reports.close()
            for p in suspects:
                yield self._alone(p)

    @classmethod
    def _next(cls, reports, flight: dict) -> Iterator[Outcome]:
        """Wait for what comes next: an outcome, or the end of a chunk whose outcomes are all in
        (waiting on the queue then only let a finished chunk's worker idle to the timeout: up to
        0.2 s a chunk, a ~60-chunk batch's 10 s)."""
        settled = [f for f, left in flight.items() if not left]
        if settled:
            cf.wait(settled, timeout=0.2)
            yield from cls._reported(reports, flight, block=False)
        else:
            yield from cls._reported(reports, flight, block=True)

    @staticmethod
    def _reported(reports, flight: dict, block: bool) -> Iterator[Outcome]:
        """Outcomes the workers have sent: at least one (or a moment's wait) when block."""
        try:
            item = reports.get(timeout=0.2) if block else reports.get_nowait()
            while True:
                for left in flight.values():
                    left.pop(item.planned.key, None)
                if isinstance(item.frames, frame_transfer.SharedFrames):
                    item.frames = frame_transfer.take(item.frames)
                yield item
                item = reports.get_nowait()
        except queue_mod.Empty:
            return

    def _ended(self, fut, reports, flight: dict, suspects: list) -> Iterator[Outcome]:
        left = flight[fut]
        try:
            keys = fut.result()
        except cf.process.BrokenProcessPool:
            yield from self._reported(reports, flight, block=False)
            suspects += flight.pop(fut).values()
            return
        except Exception as e:
            for p in flight.pop(fut).values():
                yield Outcome(p, "failed", reason=f"{type(e).__name__}: {e}")
            return
        deadline = time.monotonic() + 60
        while any(k in left for k in keys):  # its last outcomes may still be on their way
            if time.monotonic() > deadline:  # lost with their worker: rerun (a finished one is reused)
                suspects += left.values()
                break
            yield from self._reported(reports, flight, block=True)
        del flight[fut]

    def _alone(self, p: PlannedJob) -> Outcome:
        with cf.ProcessPoolExecutor(max_workers=1, mp_context=_CONTEXT) as pool:
            try:
                return pool.submit(run_job, p, self.get_renderer).result()
            except cf.process.BrokenProcessPool:
                return Outcome(
                    p, "failed", reason="the worker process died while rendering it (crash or out of memory)"
                )
