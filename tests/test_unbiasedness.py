"""Unbiasedness with stated power, on every backend: restir, tokuyoshi2024 where its premise
holds, and the reference.

The statistic is the whole image's. Per seed s, r_s = sum lum(last frame of seed s) /
sum lum(reference) - 1, every seed against the same reference of the scene at the same
resolution, the backend's own (as the batch scores them): the backends' camera rays may hit the
other mesh where two meet (renderers/vulkan/README.md), which moves cornell's 64x48 mean by
~0.5% between Vulkan and Embree, so another backend's reference is another integrand. mean(r) estimates the relative bias plus the reference's own error e, common to every
seed, so its standard error is se^2 = var(r) / n + var(e), var(e) = sum var_lum(ref) /
(sum lum(ref))^2 from the reference's var channel. Two-sided t-test at ALPHA = 0.01 (n - 1 df).

Power (the computation the seed counts come from): a bias b is found with 80% power when
b >= mde = (the non-central t solution, ~ (t_0.995 + t_0.8) se) (significance.py). Measured on
cornell at 64x48, 3 frames: the per-seed standard deviation of r is 0.54% (restir) and 0.41%
(tokuyoshi2024 with spatial_k=0), var(e)^0.5 = 0.018%; so n = 24 seeds give se ~ 0.11%, mde
~ 0.42% < 0.5%, and n = 16 for tokuyoshi2024 mde ~ 0.46%. Each test asserts mde <= 0.5% on the
spread it measured, so an estimator that got noisier fails as underpowered instead of passing.

tokuyoshi2024's premise (docs/methods.md): MIS weights constant over a WIS average's samples.
spatial_k=0 keeps temporal reuse of a static scene only, where the balance heuristic's weights
are M_i / sum M (same surface, same target), so the WIS visibility chains over frames and the
claim must hold exactly.
"""

from __future__ import annotations

import numpy as np
import pytest
from closed_form import PLACEMENTS, expected_image, expected_sphere_image, floor_under_rect, floor_under_sphere
from render_helpers import require

from core.exr import read_exr
from core.rec709 import REC709, luminance
from pipeline.analysis.significance import minimum_detectable_effect, one_sample
from pipeline.job_scene import attach_interchange
from pipeline.scenes_index import resolve
from pipeline.usd.loader import load_scene
from renderers.base import Job

ALPHA = 0.01
BIAS = 0.005  # the bias each test must detect with 80% power
RES = (64, 48)
FRAMES = 3
BACKENDS = ("embree", "vulkan", "mitsuba")
CASES = {"restir": ({}, 24), "tokuyoshi2024": ({"spatial_k": 0}, 16)}  # method -> (premise, seeds)


def rendered(tmp, backend, scene, method, seeds, sets=None, frames=FRAMES, spp=64, res=RES):
    """The last frame of each seed, rendered through the backend's plugin (render_many: one set-up)."""
    renderer = require(backend)
    jobs = [
        attach_interchange(
            Job(
                scene=str(resolve(scene)) if not str(scene).endswith(".usda") else str(scene),
                backend=backend,
                method=method,
                out=str(tmp / f"{backend}-{method}-{s}"),
                params=dict(sets or {}),
                seed=s,
                frames=frames,
                spp=spp,
                resolution=res,
            )
        )
        for s in seeds
    ]
    out = {}
    for job, result in renderer.render_many(jobs):
        if isinstance(result, Exception):
            raise result
        out[job.seed] = read_exr(result.frames[-1])
    return [out[s] for s in seeds]


REFERENCE_SPP = {"embree": 2048, "vulkan": 2048, "mitsuba": 512}  # Mitsuba's reference costs ~8x


@pytest.fixture(scope="module")
def cornell_reference(tmp_path_factory):
    """backend -> (sum of the reference's luminance, var(e)), each rendered once per module."""
    cache = {}

    def get(backend):
        if backend not in cache:
            (ref,) = rendered(
                tmp_path_factory.mktemp("ref"),
                backend,
                "cornell",
                "reference",
                [1000],
                frames=1,
                spp=REFERENCE_SPP[backend],
            )
            total = luminance(ref.rgb.astype(np.float64)).sum()
            cache[backend] = total, (ref.var.astype(np.float64) @ REC709**2).sum() / total**2
        return cache[backend]

    return get


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("method", sorted(CASES))
def test_the_whole_image_mean_is_unbiased_with_power(tmp_path, cornell_reference, backend, method):
    sets, n = CASES[method]
    total, ref_var = cornell_reference(backend)
    frames = rendered(tmp_path, backend, "cornell", method, range(n), sets)
    r = {s: luminance(f.rgb.astype(np.float64)).sum() / total - 1 for s, f in enumerate(frames)}
    d = one_sample(r).with_common_error(ref_var)
    mde = minimum_detectable_effect(d.stderr, d.df, ALPHA)
    assert mde <= BIAS, f"underpowered: {n} seeds detect only a {mde:.2%} bias (se {d.stderr:.3%})"
    assert d.p >= ALPHA, f"{backend} {method} {sets}: whole-image bias {d.describe()}"


# Mitsuba's reference samples emitters only (no BSDF sample): 256 spp left se 0.17% on the long
# offset placement (MDE 0.59%), so it takes 512 (se ~0.12%, MDE ~0.41%).
@pytest.mark.parametrize("backend, spp", [("vulkan", 1024), ("mitsuba", 512)])
def test_the_reference_matches_the_closed_form_with_power(tmp_path, backend, spp):
    """The polygon form factor of a floor under a rect light (tests/closed_form.py; Embree's in
    test_embree_reference.py): the whole image's mean against the exact one, z from the
    reference's own var channel (one render: se = sqrt(sum var) / N). 64x64 at `spp` gives se
    ~ 0.05-0.1% of the mean, so a 0.5% bias is found with >= 80% power (asserted)."""
    for name, placement in sorted(PLACEMENTS.items()):
        path = floor_under_rect(tmp_path / f"{name}.usda", **placement)
        expected = expected_image(load_scene(path))
        (frame,) = rendered(tmp_path / name, backend, path, "reference", [1000], frames=1, spp=spp, res=None)
        got, var = frame.rgb[..., 0].astype(np.float64), frame.var[..., 0].astype(np.float64)
        rel, se = got.mean() / expected.mean() - 1, np.sqrt(var.sum()) / got.size / expected.mean()
        mde = minimum_detectable_effect(se, 10**6, ALPHA)  # one render of ~10^6 samples: normal
        assert mde <= BIAS, f"{name}: underpowered, se {se:.3%}"
        assert abs(rel) / se < 2.576, f"{backend} reference on {name}: {rel:+.3%} (se {se:.3%})"


# A small sphere light just above the floor (tests/closed_form.py floor_under_sphere: radius
# 0.05, centre 0.075 up, so the nearest shading points are 0.025 from its surface and the image's
# mean is ruled by the pixels beside it): a candidate's point drawn in the cone the sphere
# subtends at x_q and its pdf converted to the area measure (docs/spec.md "Sphere lights").
# spatial_k=0: temporal reuse only, whose per-seed spread here is 0.9-1.1% at 3 frames (measured;
# spatial reuse's is ~6%, which no seed count of a unit test resolves to 0.5%) and less at
# SPHERE_FRAMES, where the history holds more candidates, so 40 seeds give an MDE below 0.5%; no occluder, so tokuyoshi2024's image is restir's and one method stands for both.
SPHERE_LIGHT = dict(height=0.075, radius=0.05, offset=0.3)
SPHERE_SEEDS = 40
SPHERE_FRAMES = 6


@pytest.fixture(scope="module")
def sphere_scene(tmp_path_factory):
    path = floor_under_sphere(tmp_path_factory.mktemp("sphere") / "sphere.usda", **SPHERE_LIGHT)
    return path, expected_sphere_image(load_scene(path))


@pytest.mark.parametrize("backend", BACKENDS)
def test_restir_by_a_small_sphere_light_is_unbiased_against_the_closed_form(tmp_path, sphere_scene, backend):
    path, expected = sphere_scene
    frames = rendered(
        tmp_path, backend, path, "restir", range(SPHERE_SEEDS), {"spatial_k": 0}, frames=SPHERE_FRAMES, res=None
    )
    r = {s: f.rgb[..., 0].astype(np.float64).mean() / expected.mean() - 1 for s, f in enumerate(frames)}
    d = one_sample(r)
    mde = minimum_detectable_effect(d.stderr, d.df, ALPHA)
    assert mde <= BIAS, f"underpowered: {SPHERE_SEEDS} seeds detect only a {mde:.2%} bias (se {d.stderr:.3%})"
    assert d.p >= ALPHA, f"{backend} restir by a small sphere light: whole-image bias {d.describe()}"


@pytest.mark.parametrize("backend, spp", [("embree", 1024), ("vulkan", 1024), ("mitsuba", 1024)])
def test_the_reference_by_a_small_sphere_light_matches_the_closed_form(tmp_path, sphere_scene, backend, spp):
    """Embree's and Vulkan's references integrate by the methods' source pdf (the cone's), Mitsuba's
    by its own integrator: the whole image's mean against rho L r^2 h / d^3, z from the var channel
    (1024 spp: se ~0.13% of the mean, MDE ~0.45%)."""
    path, expected = sphere_scene
    (frame,) = rendered(tmp_path, backend, path, "reference", [1000], frames=1, spp=spp, res=None)
    got, var = frame.rgb[..., 0].astype(np.float64), frame.var[..., 0].astype(np.float64)
    rel, se = got.mean() / expected.mean() - 1, np.sqrt(var.sum()) / got.size / expected.mean()
    assert minimum_detectable_effect(se, 10**6, ALPHA) <= BIAS, f"underpowered, se {se:.3%}"
    assert abs(rel) / se < 2.576, f"{backend} reference by a small sphere light: {rel:+.3%} (se {se:.3%})"
