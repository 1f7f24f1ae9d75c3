"""The Embree reference against a closed form: a Lambertian floor under a rect light, no
occluder, several placements (the polygon form factor), to 0.5% in the mean and per block."""

from __future__ import annotations

import numpy as np
import pytest
from closed_form import PLACEMENTS, expected_image, floor_under_rect
from render_helpers import render

from core.exr import read_exr
from pipeline.metrics.ztest import block_ztest
from pipeline.usd.loader import load_scene


@pytest.mark.parametrize("name", sorted(PLACEMENTS))
def test_reference_matches_polygon_form_factor(tmp_path, name):
    path = floor_under_rect(tmp_path / f"{name}.usda", **PLACEMENTS[name])
    scene = load_scene(path)
    expected = expected_image(scene)
    result = render(tmp_path / "out", str(path), "reference", spp=1024)
    frame = read_exr(result.frames[0])
    got = frame.rgb[..., 0].astype(np.float64)
    # The mean over the image to 0.5%, as the issue asks; the light is white so R = G = B.
    assert abs(got.mean() / expected.mean() - 1) < 0.005
    assert np.allclose(frame.rgb[..., 0], frame.rgb[..., 1]) and np.allclose(frame.rgb[..., 0], frame.rgb[..., 2])
    # Per block, within the reference's own noise (its var channel) at a Sidak-corrected 1% level.
    z = block_ztest(got[None], expected, frame.var[..., 0], block=8, alpha=0.01)
    # One render: the spread term is absent, so the variance is the reference's alone.
    assert z.passed_fraction == 1.0, f"worst |z| {z.worst:.2f} > {z.threshold:.2f}"
