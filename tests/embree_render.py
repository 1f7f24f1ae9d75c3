"""Rendering through the real Embree plugin from tests, with the outputs read back as arrays."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pipeline.metrics.images import read_exr
from pipeline.scenes_index import resolve
from renderers.base import Job
from renderers.registry import get


def embree():
    r = get("embree")
    ok, why = r.availability()
    if not ok:
        pytest.fail(f"the Embree backend must be built for the test suite: {why}")
    return r


def render(out: Path, scene: str, method: str, *, seed: int = 0, frames: int | None = 1, spp: int = 64,
           sets: dict | None = None, resolution=None):
    job = Job(scene=str(resolve(scene)), backend="embree", method=method, out=str(out), params=sets or {},
              seed=seed, frames=frames, spp=spp, resolution=resolution)
    return embree().render(job)


def frames(result) -> list:
    return [read_exr(p) for p in result.frames]


def last_rgb(result) -> np.ndarray:
    return read_exr(result.frames[-1]).rgb.astype(np.float64)
