"""The firefly share (pipeline/metrics/fireflies.py): the share of the squared relative error the
top 0.01% of scored pixels carry, and the RMSPE without them, on images whose share is known in
closed form."""

import numpy as np
import pytest

from pipeline.metrics.fireflies import FLAG, fireflies, ruled_by_fireflies, top_count
from pipeline.metrics.rmspe import rmspe_plane


def test_a_known_share():
    """200 x 100 = 20,000 scored pixels: the top 0.01% are 2. Every pixel 10% off, two of them
    +1900% (relative error 19): squared errors 19,998 x 0.01 and 2 x 361."""
    ref = np.full((100, 200), 2.0)
    img = ref * 1.1
    img[10, 10] = img[50, 150] = 40.0
    f = fireflies(img, ref)
    want = 2 * 361 / (2 * 361 + 19_998 * 0.01)
    assert f["firefly_share"] == pytest.approx(want, rel=1e-9)
    assert f["rmspe.trimmed"] == pytest.approx(0.1, rel=1e-9)
    assert ruled_by_fireflies(f["firefly_share"]) and want > FLAG
    # the plain RMSPE carries the share: trimmed^2 (n - k) = (1 - share) RMSPE^2 n
    plain = rmspe_plane(img, ref)
    assert f["rmspe.trimmed"] ** 2 * (20_000 - 2) == pytest.approx((1 - want) * plain**2 * 20_000, rel=1e-9)


def test_uniform_error_is_no_firefly():
    """Every pixel with the same error: the top k carry exactly k / n of it."""
    ref = np.linspace(1.0, 3.0, 30_000).reshape(150, 200)
    f = fireflies(ref * 0.8, ref)
    assert f["firefly_share"] == pytest.approx(3 / 30_000, rel=1e-9)
    assert f["rmspe.trimmed"] == pytest.approx(0.2, rel=1e-9)
    assert not ruled_by_fireflies(f["firefly_share"])


def test_small_images_and_edge_cases():
    assert top_count(57_600) == 5 and top_count(1920 * 1080) == 207 and top_count(100) == 1
    assert top_count(100, share=0.0) == 0
    ref = np.ones((4, 4))
    exact = fireflies(ref, ref)
    assert np.isnan(exact["firefly_share"]) and exact["rmspe.trimmed"] == 0.0
    dark = fireflies(ref, np.zeros((4, 4)))  # nothing scored
    assert np.isnan(dark["firefly_share"]) and np.isnan(dark["rmspe.trimmed"])
    assert not ruled_by_fireflies(float("nan"))
