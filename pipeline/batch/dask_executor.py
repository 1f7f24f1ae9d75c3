"""Run the batch's jobs on a Dask distributed cluster: the same `map(jobs)` as LocalExecutor,
the same chunks of one scene and backend and the same per-chunk function (executor.run_chunk),
each chunk's outcomes yielded as it finishes so run_batch records them at once, as it does for
local jobs.

Workers render into job.out and the client (run_batch) reads the EXRs back to score them, so
the output folder must be one shared filesystem path on every worker and on the client, and
every worker needs the same checkout and set-up (docs/nightly.md, "Scale-out on Dask").
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator

from .executor import CHUNK_JOBS, Outcome, chunks, run_chunk
from .jobs import PlannedJob


def _default_renderer(name: str):
    # Resolved on the worker: its own plugins and binaries, not pickled from the client.
    from renderers import registry

    return registry.get(name)


class DaskExecutor:
    def __init__(self, scheduler: str, get_renderer: Callable | None = None, client=None, chunk_jobs: int = CHUNK_JOBS):
        self.scheduler = scheduler
        self.chunk_jobs = max(1, chunk_jobs)
        self.get_renderer = get_renderer or _default_renderer
        self.client = client  # an existing Client (tests); else one is opened per map
        self.workers = 1  # the cluster's threads when the last map began (the phases' split is summed over them)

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
            self.workers = max(1, sum(client.nthreads().values()))  # chunks that can render at once
            # References first in priority: their method jobs can only be scored after them.
            # pure=False: the same job key run twice on a long-lived cluster must render twice,
            # never return a result Dask still holds from an earlier batch.
            futures = {
                client.submit(
                    run_chunk, chunk, self.get_renderer, pure=False, priority=1 if chunk[0].is_reference else 0
                ): chunk
                for chunk in chunks(runnable, self.chunk_jobs)
            }
            for fut in as_completed(futures):
                try:
                    yield from fut.result()
                except Exception as e:  # KilledWorker (the chunk crashed its workers), lost scheduler
                    for p in futures[fut]:
                        yield Outcome(p, "failed", reason=f"on the Dask cluster: {type(e).__name__}: {e}")
        finally:
            if self.client is None:
                client.close()
