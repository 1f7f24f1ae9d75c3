"""Rendering through the real backend plugins from tests, with the outputs read back as arrays.
Every backend is part of the set-up: one that is not available fails the tests that need it."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

from core.exr import read_exr
from pipeline.job_scene import attach_interchange
from pipeline.scenes_index import resolve
from renderers.base import Job
from renderers.registry import get


def flags(**options) -> list[str]:
    """Command-line flags from keyword arguments: key=value gives --key value (`out_dir` gives
    --out-dir), a list repeats its flag, True is a bare flag, None and False are left out."""
    argv: list[str] = []
    for key, value in options.items():
        flag = "--" + key.replace("_", "-")
        if value is None or value is False:
            continue
        if value is True:
            argv.append(flag)
            continue
        for v in value if isinstance(value, (list, tuple)) else [value]:
            argv += [flag, str(v)]
    return argv


# The job each backend's command-line contract test renders through `visreuse render`.
CONTRACT_JOB = dict(method="tokuyoshi2024", frames=3, seed=4, resolution="64x48", set=["m_init=4", "spatial_k=2"])


def native_run(exe, scene: Path, method: str, out: Path, *extra: str, env=None, **options) -> tuple[dict, list]:
    """One job through a native binary's own command line (`--scene DIR --method M --out DIR` and
    `options` as flags, then `extra`): (its render.json, its frames read back). A failing binary
    fails the test with its stderr."""
    p = subprocess.run(
        [str(exe), *flags(scene=scene, method=method, out=out, **options), *extra],
        capture_output=True,
        text=True,
        env=env,
    )
    assert p.returncode == 0, f"{Path(str(exe)).name} {method}: {p.stderr}"
    record = json.loads((Path(out) / "render.json").read_text())
    return record, [read_exr(Path(out) / f) for f in record["frame_files"]]


def require(name: str):
    r = get(name)
    ok, why = r.availability()
    if not ok:
        pytest.fail(f"the {name} backend must be available for the test suite: {why}")
    return r


def embree():
    return require("embree")


def render(
    out: Path,
    scene: str,
    method: str,
    *,
    seed: int = 0,
    frames: int | None = 1,
    spp: int = 64,
    sets: dict | None = None,
    resolution=None,
):
    job = attach_interchange(
        Job(
            scene=str(resolve(scene)),
            backend="embree",
            method=method,
            out=str(out),
            params=sets or {},
            seed=seed,
            frames=frames,
            spp=spp,
            resolution=resolution,
        )
    )
    return embree().render(job)


def render_stage(
    backend: str, stage: str, out: Path, method: str, *, frames: int = 1, spp: int = 1, seed: int = 0
) -> list:
    """A USD stage (a path, authored by the test) rendered on `backend`: its frames, read."""
    job = attach_interchange(
        Job(
            scene=str(stage), backend=backend, method=method, out=str(out), params={}, seed=seed, frames=frames, spp=spp
        )
    )
    return [read_exr(p) for p in require(backend).render(job).frames]


def frames(result) -> list:
    return [read_exr(p) for p in result.frames]


def last_rgb(result) -> np.ndarray:
    return read_exr(result.frames[-1]).rgb.astype(np.float64)
