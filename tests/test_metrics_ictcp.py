"""pipeline.metrics.ictcp against colour-science, its oracle: the same ICtCp and delta E ITP as
colour.RGB_to_RGB (BT.709 -> BT.2020) then colour.RGB_to_ICtCp ("ITU-R BT.2100-2 PQ"), on
synthetic images spanning the PQ range and on a rendered frame, to float rounding."""

from __future__ import annotations

import numpy as np
import pytest

from core.rec709 import luminance
from pipeline.metrics._colour import colour
from pipeline.metrics.colour_leak import MEAN_NITS, colour_leak, delta_e_itp
from pipeline.metrics.ictcp import rec709_to_ictcp
from tests.render_helpers import last_rgb, render

# PQ raises LMS'/(its rational) to m_2 = 78.8: a rounding of 1 ulp in its base is ~1e-14 in ICtCp
ICTCP_ATOL = 1e-12
DELTA_E_RTOL = 1e-9


def colour_ictcp(rgb: np.ndarray, scale: float) -> np.ndarray:
    """What colour_leak computed through colour-science before pipeline.metrics.ictcp."""
    bt2020 = colour.RGB_to_RGB(np.clip(np.asarray(rgb, np.float64), 0, None), "ITU-R BT.709", "ITU-R BT.2020")
    return colour.RGB_to_ICtCp(np.clip(bt2020, 0, None) * scale, method="ITU-R BT.2100-2 PQ")


def colour_delta_e(image: np.ndarray, reference: np.ndarray) -> np.ndarray:
    scale = MEAN_NITS / float(np.mean(luminance(reference)))
    return colour.difference.delta_E_ITP(colour_ictcp(image, scale), colour_ictcp(reference, scale))


def hdr_image(rng, shape=(36, 64, 3)) -> np.ndarray:
    """Log-uniform values over 12 decades (PQ's whole range and past it), with black, negative
    and single-channel pixels, as float32 like a frame read from an EXR."""
    img = 10.0 ** rng.uniform(-8, 4, shape)
    img[0, :8] = 0.0
    img[1, :8] = -0.5
    img[2, :8] = [[0.0, 0.0, 3.0]]
    return img.astype(np.float32)


@pytest.mark.parametrize("scale", [1e-3, 1.0, 37.25, 1e4])
def test_ictcp_equals_colour_science(scale):
    img = hdr_image(np.random.default_rng(7))
    ours, theirs = rec709_to_ictcp(img, scale), colour_ictcp(img, scale)
    assert ours.shape == theirs.shape == img.shape
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=ICTCP_ATOL)
    assert not np.array_equal(ours[..., 0], np.zeros_like(ours[..., 0]))  # the test is not of zeros


def test_ictcp_of_one_pixel_and_of_float64():
    pixel = np.array([0.45620519, 0.03081071, 0.04091952])
    np.testing.assert_allclose(rec709_to_ictcp(pixel, 100.0), colour_ictcp(pixel, 100.0), rtol=0, atol=ICTCP_ATOL)


def test_delta_e_itp_equals_colour_science_on_noisy_images():
    rng = np.random.default_rng(8)
    ref = hdr_image(rng)
    img = (ref * rng.uniform(0.5, 1.5, ref.shape)).astype(np.float32)
    np.testing.assert_allclose(delta_e_itp(img, ref), colour_delta_e(img, ref), rtol=DELTA_E_RTOL, atol=1e-9)


def test_delta_e_itp_equals_colour_science_on_a_render(tmp_path):
    """A real frame: the colour_leak scene, a method against a higher-spp reference."""
    ref = last_rgb(render(tmp_path / "ref", "colour_leak", "reference", spp=256, resolution=(64, 36)))
    img = last_rgb(render(tmp_path / "img", "colour_leak", "tokuyoshi2024", seed=3, resolution=(64, 36)))
    theirs = colour_delta_e(img, ref)
    assert np.mean(theirs) > 0.1  # the images differ: the comparison is not of zeros
    np.testing.assert_allclose(delta_e_itp(img, ref), theirs, rtol=DELTA_E_RTOL, atol=1e-9)
    leak = colour_leak(img, ref)
    assert leak["delta_e_itp"] == pytest.approx(float(np.mean(theirs)), rel=DELTA_E_RTOL)


def test_delta_e_itp_from_planes_is_colour_sciences_bit_for_bit():
    """The reference's I, T, P planes kept across frames give colour.difference.delta_E_ITP's
    values exactly (the same operations on the same values)."""
    from pipeline.metrics.colour_leak import _delta_e_itp_planes, _itp_planes

    rng = np.random.default_rng(3)
    a, b = rng.random((40, 30, 3)) - 0.3, rng.random((40, 30, 3)) - 0.3
    theirs = np.asarray(colour.difference.delta_E_ITP(a, b))
    np.testing.assert_array_equal(_delta_e_itp_planes(_itp_planes(a), _itp_planes(b)), theirs)


def test_a_reference_kept_by_array_gives_what_its_pixels_give():
    """delta E ITP against a reference array seen before (kept by the array) equals the value
    against a copy of it (kept by its pixels, or computed)."""
    rng = np.random.default_rng(4)
    ref = rng.random((24, 16, 3)).astype(np.float32)
    img = (ref * rng.uniform(0.5, 1.5, ref.shape)).astype(np.float32)
    first = delta_e_itp(img, ref)
    np.testing.assert_array_equal(delta_e_itp(img, ref), first)
    np.testing.assert_array_equal(delta_e_itp(img, ref.copy()), first)
    np.testing.assert_array_equal(delta_e_itp(img * 2, ref), delta_e_itp(img * 2, ref.copy()))
