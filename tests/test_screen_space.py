"""Screen-space parameters are defined at 1920 wide and scaled with the render's width (an
`NNpx` value is exact), once in Python: the backends receive pixels, and render.json records them."""

from __future__ import annotations

import numpy as np
import pytest
from render_helpers import render

from core.exr import read_exr
from core.params import ParameterError, parse_sets, pixel_params
from pipeline.metrics.timing import rays_per_shaded_pixel


def test_a_plain_length_scales_with_the_width_and_a_px_length_does_not():
    defaults = parse_sets({})
    assert pixel_params(defaults, 1920)["spatial_radius"] == 32.0
    assert pixel_params(defaults, 320)["spatial_radius"] == pytest.approx(32.0 / 6)
    assert pixel_params(defaults, 320)["max_distance"] == pytest.approx(16.0 / 6)
    exact = parse_sets({"spatial_radius": "12px", "max_distance": "3.5px"})
    for width in (96, 320, 1920):
        assert pixel_params(exact, width)["spatial_radius"] == 12.0
        assert pixel_params(exact, width)["max_distance"] == 3.5
    assert pixel_params(defaults, 320)["m_init"] == defaults["m_init"]


@pytest.mark.parametrize("value", ["0", "0px", "-2px", "widepx", "12 pixels"])
def test_a_bad_length_is_named(value):
    with pytest.raises(ParameterError, match="spatial_radius"):
        parse_sets({"spatial_radius": value})


def test_the_backend_receives_the_scaled_pixels(tmp_path):
    """At 96 wide the default 32 (at 1920) is 1.6 px: the same image as an explicit 1.6px, and
    not the image of an explicit 32px (so the scaling reaches the renderer)."""
    res = (96, 54)
    scaled = render(tmp_path / "scaled", "colour_leak", "tokuyoshi2024", seed=3, frames=2, resolution=res)
    exact = render(
        tmp_path / "exact",
        "colour_leak",
        "tokuyoshi2024",
        seed=3,
        frames=2,
        resolution=res,
        sets={"spatial_radius": "1.6px", "max_distance": "0.8px"},
    )
    unscaled = render(
        tmp_path / "unscaled",
        "colour_leak",
        "tokuyoshi2024",
        seed=3,
        frames=2,
        resolution=res,
        sets={"spatial_radius": "32px"},
    )
    assert scaled.record["params"]["spatial_radius"] == pytest.approx(1.6)
    assert scaled.record["params"]["max_distance"] == pytest.approx(0.8)
    assert scaled.record["job"]["params"].get("spatial_radius", 32.0) == 32.0
    last = [read_exr(r.frames[-1]).rgb for r in (scaled, exact, unscaled)]
    assert np.array_equal(last[0], last[1])
    assert not np.array_equal(last[0], last[2])


def test_rays_per_shaded_pixel_counts_only_pixels_with_a_reservoir():
    record = {
        "timings": [{"frame": 0, "shadow_rays": 999}, {"frame": 1, "shadow_rays": 50}, {"frame": 2, "shadow_rays": 70}]
    }
    m = np.zeros((10, 10))
    m[:5] = 1.0  # 50 shaded pixels, 50 background
    assert rays_per_shaded_pixel(record, [m, m, m]) == pytest.approx((1.0 + 1.4) / 2)  # frame 0 left out
    assert rays_per_shaded_pixel(record, [np.zeros((10, 10))] * 3) is None
