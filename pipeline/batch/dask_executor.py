"""Run the batch's jobs on a Dask distributed cluster: the same `map(jobs)` as LocalExecutor,
the same per-job function (executor.run_job), outcomes yielded as they finish so run_batch
records each at once, exactly as it does for local jobs.

Workers render into job.out and the client (run_batch) reads the EXRs back to score them, so
the output folder must be one shared filesystem path on every worker and on the client, and
every worker needs the same checkout and set-up (README "Scale-out on Dask").
"""
from __future__ import annotations

from typing import Callable, Iterable, Iterator

from .executor import Outcome, run_job
from .jobs import PlannedJob


def _default_renderer(name: str):
    # Resolved on the worker: its own plugins and binaries, not pickled from the client.
    from renderers import registry
    return registry.get(name)


class DaskExecutor:
    def __init__(self, scheduler: str, get_renderer: Callable | None = None, client=None):
        self.scheduler = scheduler
        self.get_renderer = get_renderer or _default_renderer
        self.client = client          # an existing Client (tests); else one is opened per map

    def map(self, jobs: Iterable[PlannedJob]) -> Iterator[Outcome]:
        from pipeline.console import progress
        jobs = list(jobs)
        bar = progress(len(jobs), f"render on {self.scheduler}", "job")
        try:
            for outcome in self._map(jobs):
                bar and bar.update()
                yield outcome
        finally:
            bar and bar.close()

    def _map(self, jobs: list[PlannedJob]) -> Iterator[Outcome]:
        from distributed import Client, as_completed
        for p in jobs:
            if p.skip:
                yield Outcome(p, "skipped", reason=p.skip)
        runnable = [p for p in jobs if not p.skip]
        client = self.client or Client(self.scheduler)
        try:
            # References first in priority: their method jobs can only be scored after them.
            # pure=False: the same job key run twice on a long-lived cluster must render twice,
            # never return a result Dask still holds from an earlier batch.
            futures = {client.submit(run_job, p, self.get_renderer, pure=False,
                                     priority=1 if p.is_reference else 0): p for p in runnable}
            for fut in as_completed(futures):
                p = futures[fut]
                try:
                    yield fut.result()
                except Exception as e:   # KilledWorker (the job crashed its workers), lost scheduler
                    yield Outcome(p, "failed", reason=f"on the Dask cluster: {type(e).__name__}: {e}")
        finally:
            if self.client is None:
                client.close()
