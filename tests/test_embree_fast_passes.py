"""The Embree passes' batched loops (structure-of-arrays candidates, SIMD targets, camera rays
and a row's shadow rays as Embree packets) give the same images as the plain per-candidate loops that state the algebra
(VISREUSE_EMBREE_SCALAR_PASSES=1): bit for bit, every channel, on every bundled scene (each
emitter type the scenes hold) and methods covering initial visibility, the final ray (restir),
the WIS / selected / RGB visibility chains and the reference. The scalar loops trace one
rtcOccluded1 a ray, the batched ones rtcOccluded16 packets: the same answers are asserted here.

Why exact equality and not a tolerance: the batched code computes every float with the same
expression in the same order (SIMD lanes round sqrt and division as the scalar instructions
do), so any difference is a bug, not reassociation; a selection that flips on one ulp would move
a whole pixel, which no per-pixel tolerance would describe."""

from __future__ import annotations

import numpy as np
import pytest
from render_helpers import render

from core.exr import read_exr
from pipeline.scenes_index import bundled

METHODS = ("restir", "bitterli2020", "tokuyoshi2024", "tokuyoshi2024-rgb", "reference")
SCENES = [p.stem for p in bundled()]


def _frames(result):
    return [read_exr(p) for p in result.frames]


@pytest.mark.parametrize("scene", SCENES)
def test_batched_passes_match_scalar_loops(tmp_path, monkeypatch, scene):
    for method in METHODS:
        frames = 1 if method == "reference" else 2
        results = {}
        for mode in ("0", "1"):
            monkeypatch.setenv("VISREUSE_EMBREE_SCALAR_PASSES", mode)
            results[mode] = render(
                tmp_path / f"{method}-{mode}", scene, method, seed=3, frames=frames, spp=4, resolution=(48, 27)
            )
        fast, scalar = _frames(results["0"]), _frames(results["1"])
        assert len(fast) == len(scalar) == frames
        for f, (a, b) in enumerate(zip(fast, scalar)):
            assert np.array_equal(a.rgb, b.rgb), f"{scene} {method} frame {f}: rgb differs"
            for name in b.aux:
                assert np.array_equal(a.aux[name], b.aux[name]), f"{scene} {method} frame {f}: {name} differs"
        ms = [t["shadow_rays"] for t in results["0"].record["timings"]]
        assert ms == [t["shadow_rays"] for t in results["1"].record["timings"]], f"{scene} {method}: ray counts differ"


def test_scalar_switch_is_honoured(tmp_path, monkeypatch):
    """The comparison above means something only if the switch reaches the binary: the record
    says which loops ran."""
    monkeypatch.setenv("VISREUSE_EMBREE_SCALAR_PASSES", "1")
    scalar = render(tmp_path / "s", "cornell", "tokuyoshi2024", frames=1, spp=4, resolution=(16, 9))
    monkeypatch.setenv("VISREUSE_EMBREE_SCALAR_PASSES", "0")
    fast = render(tmp_path / "f", "cornell", "tokuyoshi2024", frames=1, spp=4, resolution=(16, 9))
    assert scalar.record["passes_loops"] == "scalar"
    assert fast.record["passes_loops"] == "batched"
