"""Rendering through the real backend plugins from tests, with the outputs read back as arrays.
Every backend is part of the set-up: one that is not available fails the tests that need it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from core.exr import read_exr
from pipeline.job_scene import attach_interchange
from pipeline.scenes_index import resolve
from renderers.base import Job
from renderers.registry import get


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


def frames(result) -> list:
    return [read_exr(p) for p in result.frames]


def last_rgb(result) -> np.ndarray:
    return read_exr(result.frames[-1]).rgb.astype(np.float64)
