"""The denoiser's auxiliary images every backend writes beside RGB (docs/interchange.md "Render
output": aux.albedo.R/G/B and aux.normal.X/Y/Z, the camera ray through the pixel centre's hit):
the three backends agree on them, on a textured scene, for a method job and a reference."""

from __future__ import annotations

import numpy as np
import pytest
from render_helpers import require

from core.exr import read_exr
from pipeline.job_scene import attach_interchange
from pipeline.scenes_index import resolve
from renderers.base import Job

RESOLUTION = (64, 36)


def _frame(tmp_path, backend: str, method: str):
    job = attach_interchange(
        Job(
            scene=str(resolve("shader_ball")),
            backend=backend,
            method=method,
            out=str(tmp_path / f"{backend}-{method}"),
            params={},
            seed=3,
            frames=1,
            spp=1,
            resolution=RESOLUTION,
        )
    )
    return read_exr(require(backend).render(job).frames[-1])


@pytest.mark.parametrize("method", ["tokuyoshi2024", "reference"])
def test_three_backends_agree_on_albedo_and_normal(tmp_path, method):
    frames = {b: _frame(tmp_path, b, method) for b in ("embree", "vulkan", "mitsuba")}
    e = frames["embree"]
    assert e.albedo is not None and e.normal is not None
    hit = np.linalg.norm(e.normal, axis=-1) > 0.5
    # Unit normals where the camera ray hits, zeros where it misses (the textured ball, its floor
    # and the background all in view).
    np.testing.assert_allclose(np.linalg.norm(e.normal[hit], axis=-1), 1.0, atol=1e-5)
    assert 0.2 < hit.mean() < 1.0 and not e.albedo[~hit].any() and not e.normal[~hit].any()
    assert np.unique(e.albedo[hit].round(3), axis=0).shape[0] > 20  # the texture, not a constant
    for backend in ("vulkan", "mitsuba"):
        f = frames[backend]
        assert f.albedo is not None and f.normal is not None, backend
        # The same primary hit on every backend but where a pixel centre's ray grazes an edge
        # (a float's difference in the traversal picks the other triangle): a few pixels at most.
        close_a = np.abs(f.albedo - e.albedo).max(axis=-1) <= 1e-4
        close_n = np.abs(f.normal - e.normal).max(axis=-1) <= 1e-4
        assert close_a.mean() >= 0.99 and close_n.mean() >= 0.99, (backend, close_a.mean(), close_n.mean())
