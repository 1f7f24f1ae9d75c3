"""HDR-FLIP maps come from processes of their own (pipeline/metrics/flip_process.py): the same
map as flip-evaluator's, and a FLIP process that dies does not break the maps after it."""

from __future__ import annotations

import os

import numpy as np
import pytest

from pipeline.metrics import flip_process
from pipeline.metrics.flip import flip_map


def _pair(seed: int = 3) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    ref = (rng.random((36, 64, 3)) * 4).astype(np.float32)
    img = np.clip(ref + rng.normal(0, 0.4, ref.shape), 0, None).astype(np.float32)
    return ref, img


def test_the_map_is_flip_evaluators():
    flip_evaluator = pytest.importorskip("flip_evaluator")
    ref, img = _pair()
    error, mean = flip_process.hdr_flip(ref, img)
    expected, expected_mean, _ = flip_evaluator.evaluate(ref, img, "HDR", applyMagma=False)
    assert error.shape == (36, 64)
    # Bit-equal where this process's libgomp also runs one thread; within float summation order else.
    np.testing.assert_allclose(error, np.asarray(expected)[..., 0], rtol=1e-5, atol=1e-6)
    assert mean == pytest.approx(expected_mean, rel=1e-5)
    assert flip_map(img, ref)[1] == mean  # the metric's entry point takes the same path


def test_a_dead_flip_process_is_replaced():
    ref, img = _pair(4)
    before = flip_process.hdr_flip(ref, img)
    dying = flip_process._workers().submit(os._exit, 3)  # a crash in the library, as the pool sees it
    assert dying.exception(timeout=60) is not None
    after = flip_process.hdr_flip(ref, img)  # a fresh pool computes it
    np.testing.assert_array_equal(after[0], before[0])
    assert after[1] == before[1]
