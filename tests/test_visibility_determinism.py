"""A shadow ray's answer is a function of the ray alone, on every backend: Embree's binary traces
each with rtcOccluded1 (its packet queries gave a near tie another answer than the same ray
alone, and wyman2021 stopped equalling restir: renderers/embree/src/tracer.cpp); Mitsuba's
llvm variant hands Embree packets of the vector width, and Embree's
hybrid traversal switched between its packet and single-ray intersectors with the number of
active lanes, which round a hit's distance differently. A hit within an ulp of tfar then
depended on the neighbouring pixels, and docs/spec.md's "wyman2021 equals restir (static
scene)" failed on vpl_room at 320x180 (2-7 pixels a frame, lit in the shade pass's packets,
occluded in the spatial pass's and by Embree)."""

from __future__ import annotations

import numpy as np
import pytest
from render_helpers import require

from core.exr import read_exr
from pipeline.job_scene import attach_interchange
from pipeline.scenes_index import resolve
from pipeline.usd.loader import load_scene
from renderers.base import Job

# vpl_room at 320x180, seed 0, frame 0, pixel (x 72, y 16): x_q on the ceiling (normal -y), the
# selected VPL on the floor. The offset rule (docs/methods.md) brings the floor's hit to 0.07 ulp
# before tfar (exactly: t_floor - tfar = -3.4e-8, one float32 ulp at 4.6 is 4.8e-7), so the exact
# answer, Embree's (its restir pixel is black) and the single-ray intersector's is "occluded".
X_Q = (-1.8289191722869873, 3.0, -1.6942139863967896)
NORMAL = (0.0, -1.0, 0.0)
TO_LIGHT = (0.43742284178733826, -0.6509940028190613, 0.6203773617744446)
DISTANCE = 4.60833740234375


def visible_lanes(active: np.ndarray) -> np.ndarray:
    """Tracer.visible on vpl_room with the near-tie ray in every lane, the `active` lanes traced."""
    require("mitsuba")
    from renderers.mitsuba.env import load
    from renderers.mitsuba.passes import Tracer
    from renderers.mitsuba.scene import geometry_scene
    from renderers.mitsuba.vec import V3

    mi, dr, _, _ = load()
    geometry, _shapes = geometry_scene(load_scene(resolve("vpl_room"), resolution=(320, 180)), 0)
    n = len(active)

    def lanes(v):
        return V3(*[dr.full(mi.Float, c, n) for c in v])

    tracer = Tracer()
    seen = tracer.visible(
        geometry, lanes(X_Q), lanes(NORMAL), lanes(TO_LIGHT), dr.full(mi.Float, DISTANCE, n), mi.Bool(active)
    )
    assert tracer.rays == int(active.sum())
    return seen.numpy()


def test_a_shadow_rays_answer_does_not_depend_on_the_other_lanes():
    # 64 lanes: whole packets at every vector width (4, 8, 16), all active, then one lane alone
    # in each packet position, then every third lane.
    full = visible_lanes(np.ones(64, bool))
    assert not full.any(), "full packets: the floor 0.07 ulp before tfar must occlude, as alone"
    for lane in (0, 7, 15, 33, 63):
        alone = np.arange(64) == lane
        assert not visible_lanes(alone)[lane], lane
    sparse = np.arange(64) % 3 == 0
    assert not visible_lanes(sparse)[sparse].any()


def vpl_room_frames(tmp_path, backend: str, method: str, seed: int) -> list[np.ndarray]:
    job = attach_interchange(
        Job(
            scene=str(resolve("vpl_room")),
            backend=backend,
            method=method,
            out=str(tmp_path / f"{backend}-{method}-{seed}"),
            params={},
            seed=seed,
            frames=4,  # Embree's packet rays differed from frame 0 on (14 pixels in 4 frames)
            resolution=(320, 180),
        )
    )
    return [read_exr(p).rgb for p in require(backend).render(job).frames]


@pytest.mark.parametrize("backend", ["embree", "mitsuba", "vulkan"])
@pytest.mark.parametrize("seed", [0])
def test_wyman2021_equals_restir_on_a_static_scene(tmp_path, backend, seed):
    """docs/spec.md: under the default schedule a static scene's wyman2021 shades with the
    visibility the candidates' rays found from x_q, which is restir's final ray: the same image,
    bit for bit (both are one compiled pipeline of float32 arithmetic on the same samples)."""
    restir = vpl_room_frames(tmp_path, backend, "restir", seed)
    wyman = vpl_room_frames(tmp_path, backend, "wyman2021", seed)
    for f, (a, b) in enumerate(zip(restir, wyman)):
        differ = np.argwhere((a != b).any(-1))
        assert len(differ) == 0, f"frame {f}: {len(differ)} pixels differ, (y, x) {differ[:5].tolist()}"
