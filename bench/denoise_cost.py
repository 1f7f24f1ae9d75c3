"""What the [denoise] stage adds to the default batch: its denoised frames counted from the
spec's own jobs (jobs.expand: every Embree method job's last frame; FLIP on the flip jobs as the
raw scoring), each frame's cost measured on real 320x180 Embree frames of three scenes: the
guided OIDN denoise (a miss of the denoised-frame cache), its scoring without FLIP
(evaluate.image_metrics, colour leak included) and HDR-FLIP of it (uncached; in its own process, so
its CPU time is not this process's), interleaved repeats, wall time and the process's CPU time
(OIDN runs on every core).

    PYTHONPATH=$PWD .venv/bin/python bench/denoise_cost.py [REPEATS]"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from core.exr import read_exr
from pipeline.batch.evaluate import image_metrics
from pipeline.batch.jobs import expand
from pipeline.batch.run import flip_jobs
from pipeline.batch.spec import load
from pipeline.denoise import cache, oidn_filter
from pipeline.job_scene import attach_interchange
from pipeline.metrics.flip import _prepare
from pipeline.metrics.flip_process import hdr_flip
from pipeline.scenes_index import resolve
from renderers.base import Job
from renderers.registry import get

SCENES = ("petit_coin", "shader_ball", "colour_leak")


def _render(scene: str, method: str, out: Path, spp: int = 64):
    seed = 1000 if method == "reference" else 0
    job = Job(str(resolve(scene)), "embree", method, str(out), {}, seed, 4, spp, resolution=(320, 180))
    return [read_exr(f) for f in get("embree").render(attach_interchange(job)).frames]


def _timed(fn, *args, **kwargs) -> tuple[float, float]:
    w, c = time.perf_counter(), time.process_time()
    fn(*args, **kwargs)
    return time.perf_counter() - w, time.process_time() - c


def main(repeats: int = 5) -> None:
    spec = load()
    jobs, _ = expand(spec, tempfile.mkdtemp())
    denoised = [p for p in jobs if not p.is_reference and spec.denoise.applies(p.job.backend)]
    flipped = flip_jobs(spec, jobs)
    n_flip = sum(1 for p in denoised if flipped(p))
    tmp = Path(tempfile.mkdtemp())
    frames = {
        s: (_render(s, "tokuyoshi2024", tmp / s)[-1], _render(s, "reference", tmp / f"{s}-ref")[-1]) for s in SCENES
    }
    costs: dict[str, list[tuple[float, float]]] = {"denoise": [], "score": [], "flip": []}
    for r in range(repeats):  # interleaved: each repeat runs every part on every scene
        for s, (f, ref) in frames.items():
            out = tmp / f"d{r}{s}"  # a fresh cache folder: every denoise is a miss
            costs["denoise"].append(_timed(cache.denoised_frame, f, out))
            rgb = cache.denoised_frame(f, out).rgb
            costs["score"].append(_timed(image_metrics, rgb, ref.rgb, leak=True, with_flip=False))
            costs["flip"].append(_timed(hdr_flip, _prepare(ref.rgb), _prepare(rgb)))  # uncached
    print(f"{oidn_filter.version()}; load {os.getloadavg()[0]:.1f}; {repeats} repeats x {len(SCENES)} scenes")
    med = {}
    for part, v in costs.items():
        wall, cpu = np.array(v).T
        med[part] = float(np.median(wall))
        print(
            f"  {part:8s} wall {1e3 * med[part]:7.1f} ms (IQR {1e3 * np.percentile(wall, 25):.1f}-"
            f"{1e3 * np.percentile(wall, 75):.1f}), CPU {1e3 * float(np.median(cpu)):7.1f} ms"
        )
    total = len(denoised) * (med["denoise"] + med["score"]) + n_flip * med["flip"]
    print(f"default batch: {len(denoised)} denoised frames ({n_flip} with FLIP): ~{total:.0f} s of wall time added")


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:]))
