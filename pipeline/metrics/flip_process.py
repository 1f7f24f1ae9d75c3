"""HDR-FLIP maps computed in processes of their own, one thread each.

Why not in the scoring threads: flip-evaluator holds the GIL for a whole map (~0.6 s at
320x180), so while one thread ran FLIP the batch's other scoring threads stood still (8 maps
in a pool of 2 threads took the time of 8 in a row), and its own OpenMP threads used the second
core at a 40% loss (a map 0.68 s of CPU on one thread, ~0.96 s on two). In a pool of
single-threaded processes, one a core, the maps run beside each other and beside the rest of the
scoring (bench/README.md, session 9). One thread also makes a map's mean the same bits on every
machine, whatever its core count.

The processes are spawned on the first map and live as long as the interpreter; one that dies
(a crash in the library) fails the map it was computing, and the next map starts a new pool.
"""

from __future__ import annotations

import os
import threading
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from multiprocessing import get_context

import numpy as np

_pool: ProcessPoolExecutor | None = None
_lock = threading.Lock()


def _start_worker() -> None:
    """In a FLIP process, before flip-evaluator (and its libgomp, which reads these when it
    loads) is imported: one thread, sleeping rather than spinning when idle."""
    os.environ["OMP_NUM_THREADS"] = "1"
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    import flip_evaluator  # noqa: F401 - loaded now, with the settings above


def _map_here(reference: np.ndarray, image: np.ndarray) -> tuple[np.ndarray, float]:
    import flip_evaluator

    error, mean, _ = flip_evaluator.evaluate(reference, image, "HDR", applyMagma=False)
    return np.asarray(error)[..., 0], float(mean)


def _workers() -> ProcessPoolExecutor:
    global _pool
    with _lock:
        if _pool is None:
            _pool = ProcessPoolExecutor(
                max_workers=max(1, os.cpu_count() or 1), mp_context=get_context("spawn"), initializer=_start_worker
            )
        return _pool


def _discard(broken: ProcessPoolExecutor) -> None:
    global _pool
    with _lock:
        if _pool is broken:
            _pool = None
    broken.shutdown(wait=False, cancel_futures=True)


def hdr_flip(reference: np.ndarray, image: np.ndarray) -> tuple[np.ndarray, float]:
    """flip_evaluator.evaluate(reference, image, "HDR") in a FLIP process: the (H, W) error
    map and its mean. Inputs as flip_evaluator takes them (nonnegative HxWx3 float32). A pool
    an earlier map broke is replaced; a process that dies on this map fails it (RuntimeError)."""
    for _attempt in (1, 2):  # the second with a new pool
        pool = _workers()
        try:
            future = pool.submit(_map_here, reference, image)
        except BrokenProcessPool:  # broken before this map: start a new one
            _discard(pool)
            continue
        try:
            return future.result()
        except BrokenProcessPool as e:
            _discard(pool)
            raise RuntimeError(f"the HDR-FLIP process died while computing a map ({e})") from e
    raise RuntimeError("no HDR-FLIP process could be started")
