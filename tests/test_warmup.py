"""Warm-up is not a frame (issue 28): a backend's once-a-process cost (Dr.Jit's kernel
compilation, Vulkan's pipelines, Embree's first frames) is paid before the timed frames and
recorded as render.json's `warmup` and the store's `warmup_ms`. Mitsuba is checked in a fresh
process, where every kernel is new to it: its timed frames build none (Dr.Jit's own kernel
history counts them), which without the warm-up they would (frames 0 and 1 trace kernels of
their own)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from render_helpers import require

from pipeline.metrics.timing import timing_summary

RENDER = """
import sys
from core.params import parse_sets
from pipeline.job_scene import attach_interchange
from renderers.base import Job
from renderers.registry import get

out = sys.argv[1]
jobs = [
    attach_interchange(Job(scene="scenes/usd/cornell.usda", backend="mitsuba", method=m, out=f"{out}/{m}-{s}",
                           params=parse_sets({}), seed=s, frames=3, resolution=(24, 16)))
    for s in (0, 1) for m in ("wyman2021", "tokuyoshi2024")
]
for job, result in get("mitsuba").render_many(jobs):
    if isinstance(result, Exception):
        raise result
"""


def test_mitsuba_compiles_before_the_timed_frames(tmp_path):
    require("mitsuba")
    root = Path(__file__).resolve().parent.parent
    subprocess.run([sys.executable, "-c", RENDER, str(tmp_path)], check=True, cwd=root, timeout=600)
    records = {p.parent.name: json.loads(p.read_text()) for p in tmp_path.glob("*/render.json")}
    assert len(records) == 4
    for method in ("wyman2021", "tokuyoshi2024"):
        first, second = records[f"{method}-0"], records[f"{method}-1"]
        # The method's first job warmed up: two throwaway frames, whose kernels were new here.
        assert first["warmup"]["frames"] == 2 and first["warmup"]["kernels"] > 0
        assert first["warmup"]["wall_ms"] > 0 and first["warmup"]["ms"] >= 0
        # Its second job found them compiled and warmed up nothing.
        assert second["warmup"]["frames"] == 0 and second["warmup"]["ms"] == 0
        # No timed frame of either job built a kernel: the compilation is out of the frames.
        assert first["kernels_compiled_in_frames"] == 0 and second["kernels_compiled_in_frames"] == 0
        assert [t["frame"] for t in first["timings"]] == [0, 1, 2]
        summary = timing_summary(first)
        assert summary["warmup_ms"] == first["warmup"]["ms"] and summary["kernels_compiled_in_frames"] == 0


def test_native_backends_record_their_warmup(tmp_path):
    """Embree warms up its process's first method job; Vulkan records its pipelines' creation."""
    from core.params import parse_sets
    from pipeline.job_scene import attach_interchange
    from renderers.base import Job
    from renderers.registry import get

    for backend in ("embree", "vulkan"):
        require(backend)
        jobs = [
            attach_interchange(
                Job(
                    scene="scenes/usd/cornell.usda",
                    backend=backend,
                    method="restir",
                    out=str(tmp_path / f"{backend}-{s}"),
                    params=parse_sets({}),
                    seed=s,
                    frames=3,
                    resolution=(24, 16),
                )
            )
            for s in (0, 1)
        ]
        results = [r for _, r in get(backend).render_many(jobs)]
        assert not [r for r in results if isinstance(r, Exception)], results
        first, second = (r.record["warmup"] for r in results)
        if backend == "embree":
            assert first["frames"] == 2 and first["wall_ms"] > 0 and second["frames"] == 0 and second["ms"] == 0
        else:  # a kept binary may have made them for an earlier list: made once, then reused
            assert first["pipelines_made"] >= 0 and second["pipelines_made"] == 0 and second["ms"] == 0
            assert (first["ms"] > 0) == (first["pipelines_made"] > 0)
        assert timing_summary(results[0].record)["warmup_ms"] == first["ms"]
