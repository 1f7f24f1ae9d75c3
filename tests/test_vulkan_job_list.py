"""The Vulkan binary's job list (`--scene DIR --jobs FILE`): one process keeps its device and its
compute pipelines across the jobs (src/pipeline_cache.h: keyed by pass and specialization
values), so a later job with the same switches makes no pipeline, one that changes a switch
makes only the pass it specializes, and every job's frames are bit for bit those of the same
job rendered alone. render.json `job_ms` times the steps outside the frames."""

from __future__ import annotations

import json
import subprocess

import numpy as np
from render_helpers import native_run, require

from core.exr import read_exr

RES = (32, 24)
PASSES = 5  # gbuffer, initial, temporal, spatial, shade


def _jobs(tmp_path):
    jobs = [
        {"id": "a", "method": "restir", "seed": 0},
        {"id": "b", "method": "restir", "seed": 1},
        {"id": "c", "method": "restir", "seed": 2, "params": {"spatial_k": 2}},
        {"id": "d", "method": "tokuyoshi2024", "seed": 0},
    ]
    for job in jobs:
        job.update(out=str(tmp_path / "list" / job["id"]), frames=2)
    return jobs


def test_a_job_list_reuses_pipelines_and_renders_each_job_as_alone(tmp_path, interchange_folder):
    exe = str(require("vulkan").binary())
    scene = interchange_folder("petit_coin", RES)
    jobs = _jobs(tmp_path)
    (tmp_path / "jobs.json").write_text(json.dumps(jobs))
    p = subprocess.run(
        [exe, "--scene", str(scene), "--jobs", str(tmp_path / "jobs.json")], capture_output=True, text=True
    )
    assert p.returncode == 0, p.stderr
    records = {j["id"]: json.loads((tmp_path / "list" / j["id"] / "render.json").read_text()) for j in jobs}
    made = {i: r["pipelines"]["made"] for i, r in records.items()}
    assert made["a"] == PASSES and records["a"]["pipelines"]["reused"] == 0
    assert made["b"] == 0 and records["b"]["pipelines"]["reused"] == PASSES  # another seed: the same pipelines
    assert made["c"] == 1  # spatial_k specializes the spatial pass alone
    assert 1 <= made["d"] < PASSES  # another method shares the passes whose switches agree (the G-buffer at least)
    for i, r in records.items():
        steps = r["job_ms"]["cpu"]
        assert {"buffers", "pipelines", "descriptors", "exr", "readback", "teardown"} <= set(steps), i
        assert all(v >= 0 for v in [*steps.values(), *r["job_ms"]["wall"].values()]), i
    assert "device" in records["a"]["job_ms"]["wall"] and "device" not in records["b"]["job_ms"]["wall"]
    for job in jobs:
        alone = tmp_path / "alone" / job["id"]
        alone.mkdir(parents=True)
        extra = [a for k, v in job.get("params", {}).items() for a in ("--set", f"{k}={v}")]
        record, frames = native_run(exe, scene, job["method"], alone, *extra, seed=job["seed"], frames=2)
        assert record["pipelines"]["made"] == PASSES
        listed = records[job["id"]]
        assert [t["rays"] for t in listed["timings"]] == [t["rays"] for t in record["timings"]], job["id"]
        for name, frame in zip(listed["frame_files"], frames):
            other = read_exr(tmp_path / "list" / job["id"] / name)
            assert np.array_equal(other.rgb.view(np.uint32), frame.rgb.view(np.uint32)), (job["id"], name)
            for channel in ("vbar", "W", "M"):
                assert np.array_equal(other.aux[channel].view(np.uint32), frame.aux[channel].view(np.uint32))
