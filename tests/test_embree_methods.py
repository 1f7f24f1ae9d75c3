"""Every method of docs/spec.md on the Embree backend: the facts the spec says are worth a test.

Statistical tests use fixed seeds and tolerances from the measured variance: unbiasedness by the
whole image's mean over seeds against the reference with its own variance channels, at a stated
power (assert_unbiased)."""

from __future__ import annotations

import numpy as np
import pytest
from render_helpers import render

from core.exr import read_exr
from core.rec709 import REC709, luminance
from pipeline.analysis.significance import minimum_detectable_effect, one_sample
from pipeline.metrics.rmspe import rmspe as rmspe_metric

SEEDS = range(16)
FRAMES = 3  # temporal reuse runs; the last frame is tested


@pytest.fixture(scope="module")
def renders(render_cache):
    """(scene, method, seed, sets) -> result, each rendered once per session (conftest.py)."""

    def get(scene, method, seed=0, frames=FRAMES, spp=64, resolution=None, **sets):
        key = ("plugin", "embree", scene, method, seed, frames, spp, resolution, tuple(sorted(sets.items())))
        return render_cache.get(
            key,
            lambda out: render(out, scene, method, seed=seed, frames=frames, spp=spp, sets=sets, resolution=resolution),
        )

    return get


def last_frame(result):
    return read_exr(result.frames[-1])


def reference(renders, scene, spp=2048):
    return read_exr(renders(scene, "reference", seed=1000, frames=1, spp=spp).frames[0])


def seed_stack(renders, scene, method, **sets):
    return np.stack([last_frame(renders(scene, method, seed=s, **sets)).rgb for s in SEEDS]).astype(np.float64)


def assert_unbiased(renders, scene, method, channel_fn=luminance, channel_var=REC709**2, **sets):
    """The whole image's mean over SEEDS against the reference, as tests/test_unbiasedness.py
    (its docstring has the statistic and the power computation): per seed sum(channel) /
    sum(reference's) - 1, the reference's own variance added; asserts that a 0.5% bias would be
    found with 80% power at ALPHA 0.01 on the measured spread, and that none is. At the scenes'
    own 160x120 the per-seed spread is ~0.2-0.3%: 16 seeds detect ~0.2%."""
    ref = reference(renders, scene)
    stack = seed_stack(renders, scene, method, **sets)
    total = channel_fn(ref.rgb.astype(np.float64)).sum()
    r = {s: channel_fn(img).sum() / total - 1 for s, img in zip(SEEDS, stack)}
    d = one_sample(r).with_common_error((ref.var.astype(np.float64) @ channel_var).sum() / total**2)
    mde = minimum_detectable_effect(d.stderr, d.df, 0.01)
    assert mde <= 0.005, f"{method}: underpowered, {len(r)} seeds detect only {mde:.2%}"
    assert d.p >= 0.01, f"{method} {sets} on {scene}: whole-image bias {d.describe()}"
    return stack, ref


def relative_bias(stack, ref):
    """Signed relative error of the seed mean in luminance, and its standard error."""
    lum = np.stack([luminance(i) for i in stack])
    per_seed = lum.sum(axis=(1, 2)) / luminance(ref.rgb).sum() - 1
    return per_seed.mean(), per_seed.std(ddof=1) / np.sqrt(len(per_seed))


def test_wyman2021_equals_restir_in_a_static_scene(renders):
    for seed in (0, 7):
        a = renders("cornell", "restir", seed=seed, frames=4)
        b = renders("cornell", "wyman2021", seed=seed, frames=4)
        for fa, fb in zip(a.frames, b.frames):
            assert np.array_equal(read_exr(fa).rgb, read_exr(fb).rgb)


def test_restir_is_unbiased_on_a_scene_with_shadows(renders):
    assert_unbiased(renders, "cornell", "restir")


def test_tokuyoshi2024_is_unbiased_where_its_premise_holds_in_every_channel(renders):
    """Temporal reuse of a static scene (spatial_k=0): constant MIS weights, so the WIS visibility
    average is unbiased (docs/methods.md); on a monochrome-light scene in every channel too."""
    assert_unbiased(renders, "cornell", "tokuyoshi2024", spatial_k=0)
    for c in range(3):
        weight = np.eye(3)[c]
        assert_unbiased(
            renders,
            "cornell",
            "tokuyoshi2024",
            channel_fn=lambda img, c=c: img[..., c],
            channel_var=weight,
            spatial_k=0,
        )


def test_bitterli2020_darkens(renders):
    ref = reference(renders, "cornell")
    bias, stderr = relative_bias(seed_stack(renders, "cornell", "bitterli2020"), ref)
    unbiased, unbiased_err = relative_bias(seed_stack(renders, "cornell", "restir"), ref)
    assert bias < -5 * stderr, "bitterli2020's mean error must be significantly negative"
    assert -0.10 < bias < -0.005, f"darkening of {bias:.2%} outside the pinned range"
    assert abs(unbiased) < 5 * unbiased_err + 0.002


def leak_mask(ref):
    """Pixels the reference lights (green and blue) but where the red light is hidden."""
    lum = luminance(ref.rgb)
    return (lum > 0.05 * lum.max()) & (ref.rgb[..., 0] < 0.01 * lum)


def test_colour_leak_of_tokuyoshi2024_its_reduction_and_its_removal(renders):
    ref = reference(renders, "colour_leak")
    mask = leak_mask(ref)
    assert mask.sum() > 200, "the colour-leak scene must have a region the red light does not reach"
    scale = luminance(ref.rgb)[mask].mean()

    def red_excess(method):
        """Per seed: red in the mask above the reference's, relative to the luminance there."""
        stack = seed_stack(renders, "colour_leak", method)
        per_seed = (stack[:, mask, 0].mean(axis=1) - ref.rgb[mask, 0].mean()) / scale
        return per_seed.mean(), per_seed.std(ddof=1) / np.sqrt(len(per_seed))

    leak, leak_err = red_excess("tokuyoshi2024")
    reduced, _ = red_excess("tokuyoshi2024+bitterli2020")
    removed, removed_err = red_excess("tokuyoshi2024-rgb")
    unbiased, unbiased_err = red_excess("restir")
    assert leak > 0.01 and leak > 5 * leak_err, f"the talk predicts red in the red light's shadow; got {leak:.4f}"
    assert reduced < 0.7 * leak, f"+bitterli2020 must reduce the leak: {reduced:.4f} vs {leak:.4f}"
    assert abs(removed) < 5 * removed_err + 1e-3, f"tokuyoshi2024-rgb must not leak: {removed:.5f}"
    assert abs(unbiased) < 5 * unbiased_err + 1e-3


def test_colour_bias_sees_the_leak_and_its_removal(renders):
    """pipeline.metrics.colour_bias on the same 16 seeds: the colour part of tokuyoshi2024's bias
    stands well above the estimate's noise floor; tokuyoshi2024-rgb's and restir's do not."""
    from pipeline.metrics.colour_bias import colour_bias

    ref = reference(renders, "colour_leak")
    got = {
        m: colour_bias(seed_stack(renders, "colour_leak", m), ref.rgb, ref.var)
        for m in ("tokuyoshi2024", "tokuyoshi2024-rgb", "restir")
    }
    leak = got["tokuyoshi2024"]
    assert leak["colour_bias"] > 3 * leak["noise_floor"] and leak["colour_bias"] > 0.05, leak
    for m in ("tokuyoshi2024-rgb", "restir"):
        assert got[m]["colour_bias"] < max(got[m]["noise_floor"], 0.2 * leak["colour_bias"]), (m, got[m])


def test_wis_visibility_luminance_bias_depends_on_the_mis_weights(renders):
    """docs/methods.md "Where docs/spec.md's claim and its algebra part": chained WIS visibility is
    unbiased in luminance where no WIS average sits behind a varying MIS weight (temporal=0: the
    canonical candidate's visibility is a fresh ray), and biased (measured -1.1% on colour_leak
    at 96x54, 6 frames) under the balance heuristic with spatial reuse of a temporal average.
    Paired by seed against restir (unbiased), so the reference's own error cancels. At the radius
    it was measured with: 32 px exactly (a third of the image), not the default scaled to 96 wide.
    The unbiased side is an equivalence (TOST within +-0.5% at 1%: per-seed spread ~0.3% on 16
    seeds puts the 98% interval at ~+-0.2%), not a failure to reject."""

    def difference(**sets):
        sets = {"spatial_radius": "32px", "max_distance": "16px", **sets}
        return one_sample(
            {
                s: luminance(
                    last_frame(
                        renders("colour_leak", "tokuyoshi2024", seed=s, frames=6, resolution=(96, 54), **sets)
                    ).rgb
                ).sum()
                / luminance(
                    last_frame(renders("colour_leak", "restir", seed=s, frames=6, resolution=(96, 54), **sets)).rgb
                ).sum()
                - 1
                for s in SEEDS
            }
        )

    fresh = difference(temporal=0)
    assert fresh.tost_p(0.005) < 0.01, fresh.describe()
    balance = difference()
    assert balance.p < 0.01 and balance.mean < -0.005, balance.describe()


def test_tokuyoshi2024_rgb_keeps_the_luminance_of_tokuyoshi2024(renders):
    for seed in (0, 3):
        a = last_frame(renders("colour_leak", "tokuyoshi2024", seed=seed)).rgb
        b = last_frame(renders("colour_leak", "tokuyoshi2024-rgb", seed=seed)).rgb
        assert np.allclose(luminance(a), luminance(b), rtol=1e-4, atol=1e-7)
        assert not np.allclose(a, b)  # ... while the colour differs (no leak)


def rmspe(img, ref):
    # The product's RMSPE, with the eps this test was pinned at (pixels 1000x darker than the mean).
    return rmspe_metric(img, ref.rgb, eps=1e-3 * luminance(ref.rgb).mean())


def test_tokuyoshi2024_beats_wyman2021_at_equal_rays_on_the_shadow_noise_scene(renders):
    ref = reference(renders, "petit_coin", spp=1024)
    errors = {}
    for method in ("wyman2021", "tokuyoshi2024"):
        runs = [renders("petit_coin", method, seed=s, frames=6) for s in range(4)]
        errors[method] = np.mean([rmspe(read_exr(f).rgb, ref) for r in runs for f in r.frames[2:]])
        rays = [t["rays"] for r in runs for t in r.record["timings"]]
        errors[method + ".rays"] = rays
    assert errors["wyman2021.rays"] == errors["tokuyoshi2024.rays"], "the two trace the same rays"
    assert errors["tokuyoshi2024"] < 0.9 * errors["wyman2021"], errors


def test_ray_counts_follow_each_methods_schedule(renders):
    def rays(method, **sets):
        return renders("cornell", method, seed=2, frames=2, **sets).record["timings"][-1]["rays"]

    restir, bitterli, wyman = rays("restir"), rays("bitterli2020"), rays("wyman2021")
    assert restir["initial"] == 0 and restir["spatial"] == 0 and restir["final"] > 0
    assert bitterli["initial"] > 0 and bitterli["spatial"] == 0 and bitterli["final"] > 0
    assert wyman["initial"] > 0 and wyman["spatial"] > 0 and wyman["final"] == 0
    assert rays("tokuyoshi2024") == wyman
    quarter = rays("tokuyoshi2024", rays="fraction", spatial_fraction=0.25)["spatial"]
    n = wyman["spatial"]
    # Binomial(n, 1/4): within 5 standard deviations of n/4.
    assert abs(quarter - n / 4) < 5 * np.sqrt(n * 0.25 * 0.75)
    assert rays("tokuyoshi2024", rays="fraction", spatial_fraction=0.0)["spatial"] == 0


@pytest.mark.parametrize("scene", ["cornell", "colour_leak", "hard_cases", "moving_occluder", "vpl_room"])
@pytest.mark.parametrize(
    "method",
    [
        "restir",
        "bitterli2020",
        "wyman2021",
        "tokuyoshi2024",
        "tokuyoshi2024+bitterli2020",
        "tokuyoshi2024-rgb",
        "reference",
    ],
)
def test_outputs_are_finite_and_reservoirs_well_formed(renders, scene, method):
    result = renders(scene, method, seed=5, frames=4 if method != "reference" else 1, spp=16)
    for path in result.frames:
        f = read_exr(path)
        assert np.isfinite(f.rgb).all() and (f.rgb >= 0).all()
        assert ((f.aux["vbar"] >= 0) & (f.aux["vbar"] <= 1)).all()
        assert np.isfinite(f.aux["W"]).all() and (f.aux["W"] >= 0).all()
        # An empty reservoir stays empty: no weight without a confidence behind it.
        assert not ((f.aux["M"] == 0) & (f.aux["W"] > 0)).any()
    for t in result.record["timings"]:
        assert t["rays_per_pixel"] == pytest.approx(t["shadow_rays"] / np.prod(result.record["resolution"]))


def test_instant_radiosity_lights_the_room_for_every_method(renders, tmp_path):
    """vpl_room asks for VPLs: they add the first bounce for the reference and the methods alike."""
    import subprocess

    from render_helpers import embree

    from core import interchange
    from pipeline.scenes_index import resolve
    from pipeline.usd.loader import load_scene

    with_vpl = renders("vpl_room", "reference", seed=1000, frames=1, spp=256)
    assert with_vpl.record["timings"][0]["light_path_rays"] == load_scene(resolve("vpl_room")).vpl.count
    scene = load_scene(resolve("vpl_room"))
    scene.vpl = None
    interchange.write(scene, tmp_path / "direct_only")
    subprocess.run(
        [
            str(embree().binary()),
            "--scene",
            str(tmp_path / "direct_only"),
            "--method",
            "reference",
            "--out",
            str(tmp_path),
            "--spp",
            "256",
            "--seed",
            "1000",
        ],
        check=True,
        capture_output=True,
    )
    direct = read_exr(tmp_path / "frame_0000.exr").rgb.mean()
    indirect = read_exr(with_vpl.frames[0]).rgb.mean()
    assert indirect > 1.2 * direct, "the VPLs' bounce must light the room beyond the spot's direct light"
    assert_unbiased(renders, "vpl_room", "restir")
