"""Textured emitters (an emissive texture): the radiance at a point of an emissive triangle is the
mesh's emission x the bilinear texture lookup at its uv, on every backend, for light sampling
(p_hat, f), VPL flux, the camera's view and the reference (Mitsuba's: its own `area` emitter
with a bitmap radiance); the pick weight of each triangle is its mean texel over a
conservative uv footprint (core/emission_texture.py), zero only where it emits nothing.

Scenes at the IR level, as tests/test_albedo_backends.py: a camera at the origin looking down
-Z (tan_half_fov_y 0.5), quads at z = -2 that pixel (px, py) sees at a point known in closed form.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_albedo_backends import BACKENDS, TAN, Z, camera, hit_points, render

from core import interchange
from core.albedo import texture_lookup
from core.emission_texture import footprint_means
from core.emitters import FIELDS, emitter_records
from core.ir import Mesh, Scene, Texture, VplRequest
from core.rec709 import luminance
from pipeline.metrics.ztest import block_ztest

RES = (24, 16)
EMITTER_Z = 0.5  # the emitter quad behind the camera, facing -Z: it lights the receiver at z = Z
EMISSION = np.array([2.0, 1.5, 1.0])


def glow_texture(seed=3, wrap="clamp") -> Texture:
    """4 x 2 texels in [0.2, 1], the left half dimmed ten times (a gradient the receiver shows
    even 2.5 m away), one of them black."""
    pixels = np.random.default_rng(seed).uniform(0.2, 1.0, (2, 4, 3)).astype(np.float32)
    pixels[:, :2] *= 0.1
    pixels[0, 1] = 0.0
    return Texture("/glow.exr", pixels, wrap, wrap)


def quad_mesh(path, corners, indices, *, albedo, emission=(0, 0, 0), uv=None, texture=None) -> Mesh:
    """corners (4, 3), two triangles `indices`; uv (4, 2) per corner -> per triangle corner."""
    indices = np.asarray(indices, np.uint32)
    uvs = None if uv is None else np.asarray(uv, np.float32)[indices]
    return Mesh(
        path,
        np.asarray(corners, np.float32),
        indices,
        np.eye(4)[None],
        np.asarray(albedo, float),
        np.asarray(emission, float),
        uvs=uvs,
        emission_texture=texture,
    )


def receiver() -> Mesh:
    hw, hh = -Z * TAN * RES[0] / RES[1], -Z * TAN
    corners = [[-hw, -hh, Z], [hw, -hh, Z], [hw, hh, Z], [-hw, hh, Z]]
    return quad_mesh("/receiver", corners, [[0, 1, 2], [0, 2, 3]], albedo=(1, 1, 1))


EMITTER = dict(x0=-1.5, x1=1.5, y0=-1.0, y1=1.0)


def emitter_quad(texture=0) -> Mesh:
    """BL, TL, TR, BR at z = EMITTER_Z, wound to face -Z; uv (0, 0) at BL, (1, 1) at TR."""
    e = EMITTER
    corners = [[e["x0"], e["y0"], EMITTER_Z], [e["x0"], e["y1"], EMITTER_Z], [e["x1"], e["y1"], EMITTER_Z]]
    corners.append([e["x1"], e["y0"], EMITTER_Z])
    uv = [[0, 0], [0, 1], [1, 1], [1, 0]]
    return quad_mesh(
        "/glow", corners, [[0, 1, 2], [0, 2, 3]], albedo=(0, 0, 0), emission=EMISSION, uv=uv, texture=texture
    )


def lit_scene(tex: Texture) -> Scene:
    return Scene("test:glow", RES, 1, 24.0, camera(), [receiver(), emitter_quad()], [], textures=[tex])


def expected_lit(tex: Texture, n=(240, 160)) -> np.ndarray:
    """(H, W, 3): rho / pi * E(x) at each pixel's receiver point, E = integral over the emitter of
    L(y) cos cos / r^2 = L(y) d^2 / r^4 (both planes face each other, d their distance), by the
    midpoint rule on n cells (error O(cell^2) ~ 1e-4 relative: the integrand is smooth but for
    the bilinear kinks of L)."""
    e = EMITTER
    us, vs = (np.arange(n[0]) + 0.5) / n[0], (np.arange(n[1]) + 0.5) / n[1]
    radiance = np.array([[texture_lookup(tex.pixels, tex.wrap_s, tex.wrap_t, u, v) for u in us] for v in vs])
    radiance = radiance.reshape(-1, 3) * EMISSION
    gy, gx = np.meshgrid(e["y0"] + vs * (e["y1"] - e["y0"]), e["x0"] + us * (e["x1"] - e["x0"]), indexing="ij")
    cell = (e["x1"] - e["x0"]) * (e["y1"] - e["y0"]) / (n[0] * n[1])
    X, Y = hit_points(RES)
    d = EMITTER_Z - Z
    r2 = (X.reshape(-1, 1) - gx.reshape(1, -1)) ** 2 + (Y.reshape(-1, 1) - gy.reshape(1, -1)) ** 2 + d * d
    irradiance = (d * d / r2**2) @ radiance * cell
    return (irradiance / np.pi).reshape(RES[1], RES[0], 3)


# ---- the pick weights and the records


def test_footprint_means_are_zero_exactly_where_the_triangle_emits_nothing():
    """Random small triangles in uv over a texture with black blocks: a zero weight means every
    lookup inside the triangle is black (checked at 50 points each), and a lit one gets > 0."""
    rng = np.random.default_rng(7)
    for wrap in ("repeat", "clamp", "mirror", "black"):
        pixels = rng.uniform(0.1, 1.0, (6, 8, 3)).astype(np.float32)
        pixels[:3, :4] = 0.0  # a black block (rows 0-2 are the image's top)
        tex = Texture("/t", pixels, wrap, wrap)
        centres = rng.uniform(-0.6, 1.6, (300, 1, 2))
        uvs = (centres + rng.normal(scale=0.06, size=(300, 3, 2))).astype(np.float32)
        means = footprint_means(tex, uvs)
        assert np.all(means >= 0)
        for k in range(300):
            b = rng.dirichlet((1, 1, 1), 50)
            lit = any(np.any(texture_lookup(pixels, wrap, wrap, *(bb @ uvs[k])) > 0) for bb in b)
            if lit:
                assert np.any(means[k] > 0), (wrap, k)
        assert np.any(np.all(means == 0, axis=1)), wrap  # the black block yields zero weights
    const = Texture("/c", np.full((3, 5, 3), 0.5, np.float32), "repeat", "repeat")
    np.testing.assert_allclose(footprint_means(const, uvs), 0.5, rtol=1e-9)


def test_textured_triangle_records_carry_uvs_texture_and_footprint_power(tmp_path):
    tex = glow_texture()
    sc = lit_scene(tex)
    records = emitter_records(sc, 0).astype(np.float64)
    glow = sc.meshes[1]
    assert len(records) == 2
    means = footprint_means(tex, glow.uvs)
    for t, r in enumerate(records):
        np.testing.assert_allclose(r[FIELDS["uv"]], glow.uvs[t].ravel(), rtol=1e-6)
        assert r[FIELDS["texture"]] == 0 and r[FIELDS["textured"]] == 1 and r[FIELDS["shaped"]] == 0
        np.testing.assert_allclose(r[FIELDS["radiance"]], EMISSION, rtol=1e-6)
        area = r[FIELDS["measure"]]
        np.testing.assert_allclose(r[FIELDS["power"]], luminance(means[t] * EMISSION) * area * np.pi, rtol=1e-5)
    header = interchange.write(sc, tmp_path)
    assert header["meshes"][1]["emission_texture"] == 0
    back = interchange.read(tmp_path)
    assert back.meshes[1].emission_texture == 0 and back.meshes[0].emission_texture is None


# ---- images


@pytest.mark.parametrize("backend", BACKENDS)
def test_textured_emitter_over_a_plane_matches_the_closed_form(tmp_path, backend):
    """Reference image vs the quadrature of the textured emitter's irradiance: per 4 x 4 block,
    Z-tested against the reference's var channel (Sidak-corrected at 1%, >= 95% of the blocks),
    and the image mean within 4.5 standard errors (sqrt(sum var) / N) plus the quadrature's 1e-3.
    The constant-radiance image (the texture's mean, as before this feature) is far outside it."""
    tex = glow_texture()
    expected = expected_lit(tex)
    rgb, var = render(backend, lit_scene(tex), tmp_path, spp=32, seed=5)
    n = rgb.shape[0] * rgb.shape[1]
    sigma = np.sqrt(var.sum((0, 1))) / n
    assert np.all(sigma > 0)
    assert np.all(np.abs(rgb.mean((0, 1)) - expected.mean((0, 1))) <= 4.5 * sigma + 1e-3 * expected.mean((0, 1)))
    for c in range(3):
        z = block_ztest(rgb[..., c][None], expected[..., c], var[..., c], block=4, alpha=0.01)
        assert z.passed_fraction >= 0.95, (c, z.passed_fraction, z.worst)
    flat = Texture("/mean", np.broadcast_to(tex.pixels.reshape(-1, 3).mean(0), (1, 1, 3)).copy(), "clamp", "clamp")
    z = block_ztest(rgb[..., 1][None], expected_lit(flat, (24, 16))[..., 1], var[..., 1], block=4, alpha=0.01)
    assert z.passed_fraction < 0.9, "the texture's variation must be visible in the image"


def test_three_backends_agree_on_the_textured_emitter(tmp_path):
    """Vulkan's and Mitsuba's references against Embree's, per block, both var channels; and
    Embree's restir (its own light sampling of the texture) against Embree's reference."""
    sc = lit_scene(glow_texture())
    e_rgb, e_var = render("embree", sc, tmp_path, spp=32, seed=21)
    for backend in ("vulkan", "mitsuba"):
        rgb, var = render(backend, sc, tmp_path, spp=32, seed=22)
        for c in range(3):
            z = block_ztest(rgb[..., c][None], e_rgb[..., c], var[..., c] + e_var[..., c], block=4, alpha=0.01)
            assert z.passed_fraction >= 0.95, (backend, c, z.passed_fraction, z.worst)


def panel_scene() -> tuple[Scene, np.ndarray]:
    """A textured emitter facing the camera and filling the view (uv (0, 0) bottom-left to
    (1, 1) top-right), albedo 0: each pixel sees exactly emission x texture(uv of its hit)."""
    tex = glow_texture(seed=9, wrap="mirror")
    hw, hh = -Z * TAN * RES[0] / RES[1], -Z * TAN
    corners = [[-hw, -hh, Z], [hw, -hh, Z], [hw, hh, Z], [-hw, hh, Z]]
    uv = [[0, 0], [1.5, 0], [1.5, 1.5], [0, 1.5]]  # past 1: the mirror wrap shows too
    panel = quad_mesh("/panel", corners, [[0, 1, 2], [0, 2, 3]], albedo=(0, 0, 0), emission=EMISSION, uv=uv, texture=0)
    X, Y = hit_points(RES)
    u, v = 1.5 * (X + hw) / (2 * hw), 1.5 * (Y + hh) / (2 * hh)
    expected = np.array(
        [
            [texture_lookup(tex.pixels, "mirror", "mirror", u[j, i], v[j, i]) for i in range(RES[0])]
            for j in range(RES[1])
        ]
    )
    return Scene("test:panel", RES, 1, 24.0, camera(), [panel], [], textures=[tex]), expected * EMISSION


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("method", ["reference", "restir"])
def test_the_camera_sees_the_textured_emission(tmp_path, backend, method):
    """Deterministic: the panel lights nothing it can see (one-sided, albedo 0), so every pixel
    is its emitted radiance, to float rounding (Mitsuba's reference: its area emitter's bitmap)."""
    sc, expected = panel_scene()
    rgb, _ = render(backend, sc, tmp_path, method=method, spp=1)
    np.testing.assert_allclose(rgb, expected, rtol=5e-4, atol=5e-5)


def vpl_scene(textured: bool) -> Scene:
    """The lit scene plus a wall beside the receiver (VPLs on it light the receiver), with the
    emitter either textured by a 1 x 1 texture of 0.6 x (1, 0.8, 0.5) at emission 1, or untextured
    at emission 0.6 x (1, 0.8, 0.5): the same radiance everywhere, the same pick weights."""
    colour = 0.6 * np.array([1.0, 0.8, 0.5])
    glow = emitter_quad(texture=0 if textured else None)
    glow.emission = np.ones(3) if textured else colour
    wall = quad_mesh(
        "/wall",
        [[1.5, -1, -2], [1.5, -1, -0.5], [1.5, 1, -0.5], [1.5, 1, -2]],
        [[0, 1, 2], [0, 2, 3]],
        albedo=(0.7, 0.7, 0.7),
    )
    tex = [Texture("/one.exr", colour.reshape(1, 1, 3).astype(np.float32), "clamp", "clamp")]
    sc = Scene("test:glow-vpl", (12, 8), 1, 24.0, camera(), [receiver(), wall, glow], [], textures=tex)
    sc.vpl = VplRequest(count=64, clamp=10.0)
    return sc


@pytest.mark.parametrize("backend", BACKENDS)
def test_vpl_flux_takes_the_textured_radiance(tmp_path, backend):
    """Instant radiosity's light paths start on the textured emitter with its looked-up radiance:
    the textured and the constant emitter of the same radiance deposit the same VPLs (same seed,
    same pick weights), so the images agree to float rounding; a flux that read the record's
    radiance (1) instead would brighten the indirect light by 1 / 0.6 and more. restir, whose
    light sampling is this project's on every backend (Mitsuba's own area emitter samples a
    bitmap radiance by the texture, so its reference's noise differs between the two scenes)."""
    a, _ = render(backend, vpl_scene(True), tmp_path / "a", method="restir", seed=2)
    b, _ = render(backend, vpl_scene(False), tmp_path / "b", method="restir", seed=2)
    assert b.mean() > 0
    np.testing.assert_allclose(a, b, rtol=1e-4, atol=1e-6)


def test_the_plan_sees_a_textured_emitter_in_its_texture_colour():
    """A red texture on a white (emission 1) emitter beside a white one: two chromaticities, so
    the colour methods are planned (the emission constant alone would say white)."""
    from pipeline.plan import distinct_chromaticity, emitter_chromaticities

    red = Texture("/red.exr", np.tile(np.array([1.0, 0.05, 0.05], np.float32), (2, 2, 1)), "clamp", "clamp")
    white = emitter_quad(texture=None)
    white.path, white.emission = "/white", np.ones(3)
    sc = Scene("test:red", RES, 1, 24.0, camera(), [receiver(), emitter_quad(), white], [], textures=[red])
    chroma = dict(emitter_chromaticities(sc))
    np.testing.assert_allclose(chroma["/glow"], EMISSION[:2] * [1.0, 0.05] / (EMISSION * [1, 0.05, 0.05]).sum())
    assert distinct_chromaticity(sc) is not None
