"""Warm-up is not a frame: Dr.Jit traces and compiles a method's kernels the first time a process
runs them (frame 0 without a temporal history, frame 1 with one; from frame 2 on a frame's
kernels are frame 1's: seed, frame and counts are opaque), which put ~0.8 s of compilation into
the first job's frame times (issue 28: restir seed 0 824 ms a frame, seed 1 38). So before a
method's first timed frames in a process, `warm` renders WARMUP_FRAMES throwaway frames of the
same job and records what that cost as render.json's `warmup`; the timed frames then find every
kernel compiled, which `compiled_kernels` counts (render.json `kernels_compiled_in_frames`).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import drjit as dr

WARMUP_FRAMES = 2
WHAT = "Dr.Jit kernel tracing and compilation before the timed frames"


@contextmanager
def compiled_kernels() -> Iterator[dict]:
    """{"count", "ms"} of the kernels built while the block ran: Dr.Jit's kernel history, its JIT
    kernels not found in the process's memory (compiled, or loaded from Dr.Jit's disk cache), and
    their code generation and LLVM back-end milliseconds (a disk load is not in them)."""
    out = {"count": 0, "ms": 0.0}
    dr.kernel_history_clear()
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    try:
        yield out
    finally:
        history = dr.kernel_history()
        dr.set_flag(dr.JitFlag.KernelHistory, False)
        built = [
            k for k in history if k.get("type") == dr.KernelType.JIT and (not k.get("cache_hit") or k.get("cache_disk"))
        ]
        out["count"] = len(built)
        out["ms"] = float(sum(k.get("codegen_time", 0.0) + k.get("backend_time", 0.0) for k in built))


def kernel_shape(job, params: dict, raw_ray_baseline: bool) -> tuple:
    """What decides a job's kernels (not its seed or frame): its scene, method and parameters."""
    where = job.interchange or job.scene
    return (where, tuple(job.resolution or ()), job.method, json.dumps(params, sort_keys=True), raw_ray_baseline)


def warm(render_frame: Callable[[int], object], frames: int, done: bool) -> dict:
    """render.json's `warmup` (without `ms`, which `finish` adds): render_frame(f) for the first
    min(frames, WARMUP_FRAMES) frames of a throwaway frame loop, timed, unless `done` (an earlier
    job of the process had these kernels)."""
    if done:
        return {"wall_ms": 0.0, "frames": 0, "compile_ms": 0.0, "kernels": 0, "what": WHAT + ": done by an earlier job"}
    n = min(frames, WARMUP_FRAMES)
    t0 = time.perf_counter()
    with compiled_kernels() as built:
        for f in range(n):
            render_frame(f)
    wall = (time.perf_counter() - t0) * 1e3
    return {"wall_ms": wall, "frames": n, "compile_ms": built["ms"], "kernels": built["count"], "what": WHAT}


def finish(warmup: dict, timings: list[dict]) -> dict:
    """`ms`: what the warm-up took out of the timed frames, its wall time less the same frames'
    timed totals (docs/interchange.md "Render output"); 0 where no warm-up ran."""
    same = sum(t["ms"]["total"] for t in timings if t["frame"] < warmup["frames"])
    return warmup | {"ms": max(0.0, warmup["wall_ms"] - same) if warmup["frames"] else 0.0}
