"""pipeline/metrics/colour_bias.py on synthetic images with a known bias: what it must find,
what it must not (a pure darkening, correlated noise, a noisy reference), with fixed seeds."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from core.rec709 import luminance
from pipeline.metrics.colour_bias import BLOCK, colour_bias

H, W = 48, 64


def reference(rng):
    base = rng.uniform(0.2, 1.0, (H, W, 3))
    return ndimage.uniform_filter(base, size=(9, 9, 1))  # smooth colours, as lit surfaces are


def noisy(rng, ref, n, sigma, correlated=False):
    out = []
    for _ in range(n):
        noise = rng.normal(0.0, sigma, ref.shape)
        if correlated:  # spatial reuse: neighbouring pixels share samples
            noise = ndimage.gaussian_filter(noise, sigma=(3, 3, 0)) * 6.0
        out.append(ref * (1 + noise))
    return np.stack(out)


def expected(ref, shift):
    """The definition's value for a constant absolute shift, block by block (independent code)."""
    num = den = 0.0
    for by in range(0, H, BLOCK):
        for bx in range(0, W, BLOCK):
            r = ref[by : by + BLOCK, bx : bx + BLOCK].reshape(-1, 3).mean(axis=0)
            n = ref[by : by + BLOCK, bx : bx + BLOCK].shape[0] * ref[by : by + BLOCK, bx : bx + BLOCK].shape[1]
            rhat = r / np.linalg.norm(r)
            p = shift - shift @ rhat * rhat
            num += n * p @ p
            den += n * luminance(r) ** 2
    return np.sqrt(num / den)


def test_finds_a_colour_shift():
    rng = np.random.default_rng(7)
    ref = reference(rng)
    shift = np.array([0.04, -0.03, 0.0])
    got = colour_bias(noisy(rng, ref, 16, 0.25) + shift, ref)
    want = expected(ref, shift)
    assert got["colour_bias"] == pytest.approx(want, abs=3 * got["noise_floor"]) and want > 5 * got["noise_floor"]


def test_a_darkening_is_no_colour_bias():
    rng = np.random.default_rng(8)
    ref = reference(rng)
    got = colour_bias(noisy(rng, ref, 8, 0.5) * 0.8, ref)  # Bitterli-like: 20% darker, same colour
    assert got["colour_bias"] <= 2 * got["noise_floor"]


@pytest.mark.parametrize("correlated", [False, True])
def test_unbiased_noise_reads_as_no_bias(correlated):
    """The noise floor comes from the spread across seeds, so correlated noise is accounted for."""
    rng = np.random.default_rng(9)
    ref = reference(rng)
    values = [colour_bias(noisy(rng, ref, 4, 0.8, correlated), ref) for _ in range(20)]
    # Unbiased for the square: the clamped root is 0 or within the floor most of the time.
    assert np.mean([v["colour_bias"] <= v["noise_floor"] for v in values]) >= 0.9


def test_the_reference_noise_is_taken_out():
    rng = np.random.default_rng(10)
    truth = reference(rng)
    ref_var = (0.3 * truth) ** 2  # the reference's variance of its mean
    ref = truth + rng.normal(0.0, 1.0, truth.shape) * np.sqrt(ref_var)
    samples = noisy(rng, truth, 8, 0.05)  # unbiased against the truth
    with_var, without = colour_bias(samples, ref, ref_var), colour_bias(samples, ref)
    assert with_var["colour_bias"] < 0.5 * without["colour_bias"] and with_var["noise_floor"] > without["noise_floor"]


def test_needs_two_samples():
    rng = np.random.default_rng(11)
    ref = reference(rng)
    assert np.isnan(colour_bias(noisy(rng, ref, 1, 0.1), ref)["colour_bias"])
