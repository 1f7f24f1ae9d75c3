"""Run planned jobs and yield their outcomes as they finish.

`Executor.map(jobs)` is the whole interface: LocalExecutor (a process pool; workers=1 by
default since the native backends are multithreaded themselves) is here; a Dask executor is
another class with the same `map`. Each job runs in a worker process, so a backend that
crashes the interpreter takes down one job, not the batch. Workers are spawned, not forked:
a fork of a parent that already runs OpenImageIO's (or any library's) threads can deadlock.
"""
from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import sys
import time
import traceback
from dataclasses import dataclass, field
from typing import Callable, Iterable, Iterator, Protocol

from .jobs import PlannedJob, clear_partial, is_complete, mark_complete


_CONTEXT = multiprocessing.get_context("spawn")


@dataclass
class Outcome:
    planned: PlannedJob
    status: str                      # ok | failed | skipped
    reason: str = ""
    record: dict = field(default_factory=dict)   # render.json
    cached: bool = False
    seconds: float = 0.0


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


def run_job(planned: PlannedJob, get_renderer: Callable) -> Outcome:
    """Render one job (in a worker). Any exception becomes a failed outcome with its message."""
    start = time.perf_counter()
    job = planned.job
    if is_complete(job.out, planned.key):
        from renderers.base import RenderResult
        return Outcome(planned, "ok", record=RenderResult.load(job.out).record, cached=True)
    clear_partial(job.out)
    try:
        renderer = get_renderer(job.backend)
        result = renderer.render(job)
        record = result.record
        missing = [str(f) for f in result.frames if not f.is_file()]
        if missing:
            raise RuntimeError(f"render reported frames it did not write: {', '.join(missing)}")
        mark_complete(job.out, planned.key)
        return Outcome(planned, "ok", record=record, seconds=time.perf_counter() - start)
    except Exception as e:
        reason = f"{type(e).__name__}: {e}".strip()
        last = traceback.extract_tb(e.__traceback__)[-1:] if e.__traceback__ else []
        if last:
            reason += f" (at {last[0].filename}:{last[0].lineno})"
        return Outcome(planned, "failed", reason=reason, seconds=time.perf_counter() - start)


def _progress(total: int, enabled: bool):
    # A tqdm bar on a terminal, plain log lines elsewhere (pipeline/console.py).
    from pipeline.console import progress
    return progress(total, "render", "job", enabled)


class LocalExecutor:
    def __init__(self, workers: int = 1, get_renderer: Callable | None = None, progress: bool = True):
        from renderers import registry
        self.workers = max(1, workers)
        self.get_renderer = get_renderer or registry.get
        self.progress = progress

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
                    bar.set_postfix_str(f"{outcome.planned.scene.name}/{outcome.planned.job.method} "
                                        f"{outcome.status}", refresh=False)
                    bar.update()
                yield outcome
        finally:
            bar and bar.close()

    def _run(self, jobs: list[PlannedJob]) -> Iterator[Outcome]:
        # References come first (expand orders them so) and at most `workers` jobs are in
        # flight: with one worker each method job finds its reference done and is scored at
        # once, and when a worker dies (segfault, OOM kill) the suspects are few: they are
        # rerun each alone, so only the job that kills its worker is failed.
        queue = list(jobs)
        while queue:
            suspects: list[PlannedJob] = []
            with cf.ProcessPoolExecutor(max_workers=self.workers, mp_context=_CONTEXT) as pool:
                flight: dict[cf.Future, PlannedJob] = {}
                while (queue or flight) and not suspects:
                    while queue and len(flight) < self.workers:
                        p = queue.pop(0)
                        flight[pool.submit(run_job, p, self.get_renderer)] = p
                    done, _ = cf.wait(flight, return_when=cf.FIRST_COMPLETED)
                    for fut in done:
                        p = flight.pop(fut)
                        try:
                            yield fut.result()
                        except cf.process.BrokenProcessPool:
                            suspects.append(p)
                        except Exception as e:
                            yield Outcome(p, "failed", reason=f"{type(e).__name__}: {e}")
                    if suspects:   # the pool is unusable: every job still in flight is a suspect
                        suspects += flight.values()
            for p in suspects:
                yield self._alone(p)

    def _alone(self, p: PlannedJob) -> Outcome:
        with cf.ProcessPoolExecutor(max_workers=1, mp_context=_CONTEXT) as pool:
            try:
                return pool.submit(run_job, p, self.get_renderer).result()
            except cf.process.BrokenProcessPool:
                return Outcome(p, "failed", reason="the worker process died while rendering it "
                                                   "(crash or out of memory)")
