"""Metrics on synthetic arrays whose answers are worked out by hand."""

import math

import numpy as np
import pytest

from core.exr import read_exr, write_exr
from core.rec709 import luminance
from pipeline.metrics.bias_variance import bias_variance
from pipeline.metrics.colour_leak import colour_leak, dark_masks, delta_e_itp
from pipeline.metrics.flip import flip
from pipeline.metrics.rmspe import relative_mean_error, rmspe, rmspe_channels
from pipeline.metrics.temporal_delay import temporal_delay
from pipeline.metrics.timing import timing_summary


def grey(h, w, v):
    return np.full((h, w, 3), v, np.float32)


def test_luminance_weights():
    assert luminance(np.array([1.0, 0, 0])) == pytest.approx(0.2126)
    assert luminance(np.array([0, 1.0, 0])) == pytest.approx(0.7152)
    assert luminance(np.array([1.0, 1.0, 1.0])) == pytest.approx(1.0)


def test_exr_round_trip(tmp_path):
    rgb = np.random.default_rng(0).random((5, 7, 3)).astype(np.float32)
    var = rgb * 0.1
    write_exr(
        tmp_path / "f.exr", rgb, var, {"vbar": rgb[..., 0]}, {"method": "restir", "seed": 3, "params": {"m_init": 8}}
    )
    f = read_exr(tmp_path / "f.exr")
    np.testing.assert_array_equal(f.rgb, rgb)
    np.testing.assert_array_equal(f.var, var)
    np.testing.assert_array_equal(f.aux["vbar"], rgb[..., 0])
    assert f.attributes["method"] == "restir" and f.attributes["params"] == {"m_init": 8}


def test_rmspe_hand_computed():
    ref = grey(2, 2, 1.0)
    img = ref.copy()
    img[0, 0] = 1.5  # +50 % on one of four pixels
    img[1, 1] = 0.5  # -50 % on another
    # sqrt((0.25 + 0.25) / 4)
    assert rmspe(img, ref) == pytest.approx(math.sqrt(0.125))
    assert rmspe(ref, ref) == 0.0
    ch = rmspe_channels(img, ref)
    assert ch["R"] == pytest.approx(math.sqrt(0.125)) and ch["B"] == pytest.approx(math.sqrt(0.125))


def test_rmspe_skips_black_reference_pixels():
    ref = grey(1, 2, 1.0)
    ref[0, 1] = 0.0  # below eps: left out, however wrong the image is there
    img = grey(1, 2, 1.1)
    assert rmspe(img, ref) == pytest.approx(0.1)
    assert math.isnan(rmspe(img, grey(1, 2, 0.0)))


def test_relative_mean_error_sign():
    ref = grey(3, 3, 2.0)
    assert relative_mean_error(ref * 0.847, ref) == pytest.approx(-0.153)


def test_bias_variance_split():
    ref = grey(2, 2, 1.0)
    # Two seeds: 0.8 and 1.4 everywhere -> mean 1.1: bias 0.1, variance 0.09, MSE (0.04+0.16)/2
    s = [grey(2, 2, 0.8), grey(2, 2, 1.4)]
    bv = bias_variance(s, ref)
    assert bv["bias"] == pytest.approx(0.1)
    assert bv["signed_bias"] == pytest.approx(0.1)
    assert bv["variance"] == pytest.approx(0.09)
    assert bv["mse"] == pytest.approx(0.10)
    assert bv["mse"] == pytest.approx(bv["bias"] ** 2 + bv["variance"])
    assert bv["check"] < 1e-12 and bv["samples"] == 2


def test_bias_variance_identity_random():
    rng = np.random.default_rng(1)
    ref = rng.random((8, 8, 3)) + 0.5
    samples = [ref * (0.9 + 0.3 * rng.random((8, 8, 3))) for _ in range(5)]
    bv = bias_variance(samples, ref)
    assert bv["check"] < 1e-12


def test_colour_leak_red_in_green_blue_shadow():
    # Left half: lit by green+blue only (no red in the reference); right half: white.
    ref = np.zeros((2, 4, 3))
    ref[:, :2] = [0.0, 1.0, 1.0]
    ref[:, 2:] = [1.0, 1.0, 1.0]
    img = ref.copy()
    img[:, :2, 0] = 0.1  # red leaks in where there is none
    masks = dark_masks(ref)
    assert masks[:, :2, 0].all() and not masks[:, 2:, 0].any() and not masks[..., 1].any()
    out = colour_leak(img, ref)
    y_left = 0.7152 + 0.0722
    assert out["leak_R"] == pytest.approx(0.1 / y_left)
    assert out["leak"] == pytest.approx(0.1 / y_left)  # only the red mask is non-empty
    assert out["ratio_out_R"] == pytest.approx(1.0)
    assert math.isnan(out["ratio_in_R"])  # the reference has no red there
    assert out["luminance_bias"] == pytest.approx(4 * 0.2126 * 0.1 / (4 * y_left + 4))
    assert out["delta_e_itp_dark"] > 1.0 and out["delta_e_itp"] > 0


def test_colour_leak_darkening_is_not_leak():
    ref = np.zeros((2, 2, 3))
    ref[..., 1:] = 1.0
    out = colour_leak(ref * 0.85, ref)
    assert out["leak"] == pytest.approx(0.0)
    assert out["luminance_bias"] == pytest.approx(-0.15)


def test_delta_e_itp_zero_for_equal():
    img = np.random.default_rng(2).random((4, 4, 3))
    assert np.allclose(delta_e_itp(img, img), 0.0)


def moving_shadow(frames, lag=0, w=24):
    """A 4-px-wide shadow band moving 2 px per frame, delayed by `lag` frames."""
    out = []
    for f in range(frames):
        img = np.ones((8, w, 3))
        x = 2 * max(f - lag, 0)
        img[:, x : x + 4] = 0.05
        out.append(img)
    return out


def test_temporal_delay_finds_lag():
    ref = moving_shadow(8)
    assert temporal_delay(ref, ref)["delay"] == 0
    r = temporal_delay(moving_shadow(8, lag=2), ref)
    assert r["delay"] == 2 and r["cost"][2] == pytest.approx(0.0)
    assert r["edge_error"][0] == 0.0 and r["edge_error"][5] > 0


def test_temporal_delay_robust_to_noise():
    rng = np.random.default_rng(3)
    noisy = [f * (1 + 0.3 * rng.standard_normal(f.shape)) for f in moving_shadow(8, lag=1)]
    assert temporal_delay(noisy, moving_shadow(8))["delay"] == 1


def test_flip_zero_for_identical_and_grows():
    rng = np.random.default_rng(4)
    ref = rng.random((32, 32, 3)).astype(np.float32)
    assert flip(ref, ref) == pytest.approx(0.0, abs=1e-6)
    assert flip(ref * 1.5, ref) > flip(ref * 1.1, ref) > 0


def test_timing_summary():
    record = {
        "timings": [
            {"frame": 0, "ms": {"trace": 90.0, "total": 100.0}, "rays": {"trace": 1000}, "rays_per_pixel": 1.0},
            {"frame": 1, "ms": {"trace": 8.0, "total": 10.0}, "rays": {"trace": 2000}, "rays_per_pixel": 2.0},
            {"frame": 2, "ms": {"trace": 6.0, "total": 12.0}, "rays": {"trace": 2000}, "rays_per_pixel": 2.0},
            {"frame": 3, "ms": {"trace": 7.0, "total": 14.0}, "rays": {"trace": 2000}, "rays_per_pixel": 2.0},
        ]
    }
    t = timing_summary(record)
    assert t["ms_frame"] == 12.0 and t["ms.trace"] == 7.0 and t["rays_per_pixel"] == 2.0
    assert t["rays_per_s"] == pytest.approx(6000 / 0.036)


def soft_shadow(frames, lag=0.0, w=48, speed=2.0):
    """A soft-edged shadow band whose centre moves `speed` px a frame, `lag` frames late."""
    xs = np.arange(w)[None, :, None]
    out = []
    for f in range(frames):
        centre = 8 + speed * max(f - lag, 0.0)
        dark = np.clip(1.0 - np.abs(xs - centre) / 4.0, 0, 1)  # a 8-px triangle profile
        out.append(np.ones((8, w, 3)) * (1.0 - 0.9 * dark))
    return out


@pytest.mark.parametrize("lag", [0.0, 0.5, 1.25])
def test_temporal_delay_measures_fractions_of_a_frame(lag):
    r = temporal_delay(soft_shadow(10, lag=lag), soft_shadow(10), max_lag=4)
    assert r["delay_subframe"] == pytest.approx(lag, abs=0.1)


def test_subframe_delay_under_noise_and_for_a_still_shadow():
    # 20% pixel noise: one estimate spreads by ~0.15 frames (measured over 20 seeds); the mean of
    # 8 seeds within 3 of its standard errors.
    estimates = []
    for seed in range(8):
        rng = np.random.default_rng(seed)
        noisy = [f * (1 + 0.2 * rng.standard_normal(f.shape)) for f in soft_shadow(10, lag=0.5)]
        estimates.append(temporal_delay(noisy, soft_shadow(10), max_lag=4)["delay_subframe"])
    assert np.mean(estimates) == pytest.approx(0.5, abs=3 * 0.15 / np.sqrt(8))
    still = soft_shadow(6, speed=0.0)
    assert temporal_delay(still, still)["delay_subframe"] == 0.0


def test_rmspe_plane_is_the_rms_of_relative_error_bit_for_bit():
    """rmspe_plane, computed from the masked pixels alone, equals the RMS of relative_error's
    non-NaN values exactly: with a NaN pixel (a broken image), eps given or not, float32 or 64,
    and NaN where no pixel is left."""
    from pipeline.metrics.rmspe import relative_error, rmspe_plane

    rng = np.random.default_rng(5)
    ref = rng.random((50, 40)) ** 3
    img = ref * rng.uniform(0.2, 2.0, ref.shape)
    img[3, 4] = np.nan
    for dtype in (np.float64, np.float32):
        for eps in (None, 0.05, 0.5):
            rel = relative_error(img.astype(dtype), ref.astype(dtype), eps)
            expected = np.sqrt(np.mean(rel[~np.isnan(rel)] ** 2))
            assert rmspe_plane(img.astype(dtype), ref.astype(dtype), eps) == expected
    assert math.isnan(rmspe_plane(img, ref, eps=2.0))
