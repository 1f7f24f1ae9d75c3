"""Spatially varying albedo (corner colours, textures with each wrap mode) through the interchange
and every backend, tested at the IR level (scenes built here, not loaded from USD): the native
binaries run on the written interchange, Mitsuba on the IR scene.

Scenes: quads at z = -2 in front of a camera at the origin looking down -Z (tan_half_fov_y 0.5),
placed so that pixel (px, py) sees the point X = 2 x_cam, Y = 2 y_cam of its centre ray; so the
uv and barycentrics of every pixel's hit are known in closed form here.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
from closed_form import polygon_irradiance
from render_helpers import require

from core import interchange
from core.albedo import surface_albedo, texture_lookup
from core.exr import read_exr
from core.ir import Camera, Light, Mesh, Scene, Texture, VplRequest
from core.params import parse_sets
from pipeline.metrics.ztest import block_ztest
from renderers.vulkan.plugin import RAY_QUERY_LAVAPIPE_ICD

Z = -2.0
TAN = 0.5
IRRADIANCE = 2.0  # of the distant light (angle 0): exact, noise-free shading
WRAPS = ("repeat", "clamp", "mirror", "black")


def camera() -> Camera:
    return Camera("/cam", np.eye(4)[None], TAN, 0.01, 100.0)


def quad(path, x0, x1, y0, y1, *, albedo=(1, 1, 1), uv0=None, uv1=None, texture=None, corners=None) -> Mesh:
    """An axis-aligned quad at z = Z facing the camera: corners BL, BR, TR, TL; two triangles
    (BL, BR, TR) and (BL, TR, TL). uv0/uv1: the uvs at BL and TR; corners: (4, 3) colours."""
    positions = np.array([[x0, y0, Z], [x1, y0, Z], [x1, y1, Z], [x0, y1, Z]], np.float32)
    indices = np.array([[0, 1, 2], [0, 2, 3]], np.uint32)
    uvs = None
    if uv0 is not None:
        (u0, v0), (u1, v1) = uv0, uv1
        corner_uv = np.array([[u0, v0], [u1, v0], [u1, v1], [u0, v1]], np.float32)
        uvs = corner_uv[indices]
    corner_albedo = None if corners is None else np.asarray(corners, np.float32)[indices]
    return Mesh(
        path,
        positions,
        indices,
        np.eye(4)[None],
        np.array(albedo, float),
        np.zeros(3),
        corner_albedo=corner_albedo,
        uvs=uvs,
        albedo_texture=texture,
    )


def distant() -> Light:
    return Light("/sun", "distant", np.eye(4)[None], np.full(3, IRRADIANCE))  # straight down -Z


RECT = dict(width=6.0, height=4.0, z=1.0, radiance=3.0)


def rect_light() -> Light:
    m = np.eye(4)
    m[2, 3] = RECT["z"]  # behind the camera (lights are not geometry), emitting along -Z
    return Light("/rect", "rect", m[None], np.full(3, RECT["radiance"]), width=RECT["width"], height=RECT["height"])


def scene(resolution, meshes, lights, textures) -> Scene:
    return Scene("test:albedo", resolution, 1, 24.0, camera(), meshes, lights, textures=textures)


def hit_points(resolution) -> tuple[np.ndarray, np.ndarray]:
    """(X, Y) at z = Z of each pixel centre's ray, (H, W) each."""
    w, h = resolution
    px, py = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    return 2 * (2 * px / w - 1) * TAN * (w / h) * -Z / 2, 2 * (1 - 2 * py / h) * TAN * -Z / 2


def texture_image(rng, w, h, wrap_s="repeat", wrap_t="repeat") -> Texture:
    return Texture(f"/tex_{wrap_s}_{wrap_t}.png", rng.uniform(0.1, 1.0, (h, w, 3)).astype(np.float32), wrap_s, wrap_t)


# ---- renders


def native(backend: str, sc: Scene, tmp: Path, method="reference", spp=16, seed=1, env=None):
    folder, out = tmp / f"{backend}-scene", tmp / f"{backend}-{method}-out"
    interchange.write(sc, folder)
    cmd = [
        str(require(backend).binary()),
        "--scene",
        str(folder),
        "--method",
        method,
        "--out",
        str(out),
        "--spp",
        str(spp),
        "--seed",
        str(seed),
        "--frames",
        "1",
    ]
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300)
    assert p.returncode == 0, p.stderr
    return read_exr(out / "frame_0000.exr")


def mitsuba(sc: Scene, method="reference", spp=16, seed=1) -> tuple[np.ndarray, np.ndarray | None]:
    require("mitsuba")
    if method == "reference":
        from renderers.mitsuba.reference import render_reference

        rgb, var, *_ = render_reference(sc, 0, spp, seed, 0)
        return rgb, var
    from renderers.mitsuba.passes import FrameLoop

    img, _, _ = FrameLoop(sc, method, parse_sets({}), seed).render_frame(0)
    return img["rgb"], None


def render(backend: str, sc: Scene, tmp: Path, method="reference", spp=16, seed=1):
    if backend == "mitsuba":
        return mitsuba(sc, method, spp, seed)
    f = native(backend, sc, tmp, method, spp, seed)
    return f.rgb.astype(np.float64), None if f.var is None else f.var.astype(np.float64)


BACKENDS = ("embree", "vulkan", "mitsuba")


# ---- the interchange


def textured_scene(resolution=(24, 16), seed=5) -> Scene:
    """A quad filling the image with a 12 x 8 repeat texture on uv [0, 1]^2 (two pixels a texel,
    so the pixel-centre albedos average to the texture mean exactly), under the rect light."""
    rng = np.random.default_rng(seed)
    w, h = resolution
    half_w, half_h = -Z * TAN * w / h, -Z * TAN
    tex = texture_image(rng, w // 2, h // 2)
    return scene(
        resolution,
        [quad("/quad", -half_w, half_w, -half_h, half_h, albedo=(0.9, 0.8, 0.7), uv0=(0, 0), uv1=(1, 1), texture=0)],
        [rect_light()],
        [tex],
    )


def test_interchange_round_trips_albedo_fields_exactly(tmp_path):
    sc = textured_scene()
    rng = np.random.default_rng(1)
    sc.meshes.append(quad("/corners", -1, 1, -1, 1, corners=rng.uniform(0, 1, (4, 3))))
    sc.textures.append(texture_image(rng, 3, 5, "mirror", "black"))
    header = interchange.write(sc, tmp_path)
    assert header["version"] == interchange.VERSION >= 2  # albedo fields since version 2
    back = interchange.read(tmp_path)
    for a, b in zip(sc.meshes, back.meshes):
        for field in ("corner_albedo", "uvs"):
            x, y = getattr(a, field), getattr(b, field)
            assert (x is None and y is None) or (np.array_equal(x, y) and y.dtype == np.float32), field
        assert a.albedo_texture == b.albedo_texture
    assert [(t.path, t.wrap_s, t.wrap_t) for t in back.textures] == [(t.path, t.wrap_s, t.wrap_t) for t in sc.textures]
    for a, b in zip(sc.textures, back.textures):
        np.testing.assert_array_equal(a.pixels, b.pixels)
    assert interchange.scene_hash(back) == header["scene_hash"]
    changed = interchange.read(tmp_path)
    changed.textures[0].pixels[0, 0, 0] += 0.25
    assert interchange.scene_hash(changed) != header["scene_hash"]  # the hash covers the texels


def test_python_writer_refuses_inconsistent_albedo(tmp_path):
    sc = textured_scene()
    sc.meshes[0].albedo_texture = 3
    with pytest.raises(interchange.InterchangeError, match="/quad: albedo_texture 3"):
        interchange.write(sc, tmp_path)
    sc = textured_scene()
    sc.meshes[0].uvs = sc.meshes[0].uvs[:1]
    with pytest.raises(interchange.InterchangeError, match=r"/quad: uvs has shape \(1, 3, 2\)"):
        interchange.write(sc, tmp_path)


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda h: h["meshes"][0].update(albedo_texture=4), "mesh /quad: albedo_texture 4 out of range"),
        (
            lambda h: h["meshes"][0].update(corner_albedo=h["meshes"][0]["uvs"]),
            "mesh /quad: corner_albedo must have shape",
        ),
        (lambda h: h["meshes"][0].update(uvs=None), "mesh /quad: albedo_texture set but no uvs"),
        (lambda h: h["textures"][0].update(wrap_t="wobble"), 'wrap_t: "wobble" is not one of repeat'),
    ],
    ids=["texture-index", "corner-shape", "no-uvs", "wrap-name"],
)
def test_native_reader_refuses_bad_albedo_naming_it(tmp_path, edit, message):
    folder = tmp_path / "scene"
    interchange.write(textured_scene(), folder)
    header = json.loads((folder / "scene.json").read_text())
    edit(header)
    (folder / "scene.json").write_text(json.dumps(header))
    p = subprocess.run(
        [
            str(require("embree").binary()),
            "--scene",
            str(folder),
            "--method",
            "reference",
            "--out",
            str(tmp_path / "out"),
            "--spp",
            "1",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode != 0 and message in p.stderr, p.stderr


# ---- closed forms


def expected_textured(sc: Scene) -> tuple[np.ndarray, np.ndarray]:
    """Per pixel: the albedo by the definition, and the exact irradiance of the rect light / pi."""
    w, h = sc.resolution
    X, Y = hit_points(sc.resolution)
    m, t = sc.meshes[0], sc.textures[0]
    half_w, half_h = -Z * TAN * w / h, -Z * TAN
    u, v = (X + half_w) / (2 * half_w), (Y + half_h) / (2 * half_h)
    albedo = np.array(
        [
            [m.albedo * texture_lookup(t.pixels, t.wrap_s, t.wrap_t, u[j, i], v[j, i]) for i in range(w)]
            for j in range(h)
        ]
    )
    a, b, z = RECT["width"] / 2, RECT["height"] / 2, RECT["z"]
    corners = np.array([[-a, -b, z], [a, -b, z], [a, b, z], [-a, b, z]])
    x = np.stack([X.ravel(), Y.ravel(), np.full(X.size, Z)], -1)
    e = polygon_irradiance(x, np.array([0.0, 0.0, 1.0]), corners, RECT["radiance"]).reshape(h, w)
    return albedo, e / np.pi


@pytest.mark.parametrize("backend", BACKENDS)
def test_textured_image_mean_is_texture_mean_times_irradiance(tmp_path, backend):
    """Reference image mean = mean over pixels of albedo(x) E(x) / pi (E: the rect light's exact
    irradiance, Lambert's polygon formula). The pixel-centre albedos average to the texture mean
    x the constant albedo (checked: two pixels a texel, repeat wrap). Tolerance: 4.5 standard
    errors of the image mean, sqrt(sum var) / N from the reference's var channels, plus float
    rounding (1e-4 relative)."""
    sc = textured_scene()
    albedo, e_over_pi = expected_textured(sc)
    np.testing.assert_allclose(
        albedo.mean((0, 1)), sc.textures[0].pixels.astype(np.float64).mean((0, 1)) * sc.meshes[0].albedo, rtol=1e-6
    )
    rgb, var = render(backend, sc, tmp_path, spp=32, seed=3)
    n = rgb.shape[0] * rgb.shape[1]
    expected = (albedo * e_over_pi[..., None]).mean((0, 1))
    sigma = np.sqrt(var.sum((0, 1))) / n
    assert np.all(sigma > 0)
    assert np.all(np.abs(rgb.mean((0, 1)) - expected) <= 4.5 * sigma + 1e-4 * expected), (
        rgb.mean((0, 1)),
        expected,
        sigma,
    )
    # And not merely on average: each 4 x 4 block against the exact image (Sidak-corrected, 1%).
    z = block_ztest(rgb[..., 1][None], (albedo * e_over_pi[..., None])[..., 1], var[..., 1], block=4, alpha=0.01)
    assert z.passed_fraction >= 0.95, (z.passed_fraction, z.worst)


def wrap_scene(seed=7) -> tuple[Scene, np.ndarray]:
    """Four quads side by side, one per wrap mode, uvs spanning [-0.75, 1.75]^2 over 3 x 2
    textures, under the distant light (irradiance E at normal incidence: exact shading).
    Returns the scene and the expected image albedo(x) E / pi."""
    rng = np.random.default_rng(seed)
    res = (32, 8)
    textures = [texture_image(rng, 3, 2, mode, mode) for mode in WRAPS]
    meshes = [
        quad(f"/quad_{mode}", -4 + 2 * k, -2 + 2 * k, -1, 1, uv0=(-0.75, -0.75), uv1=(1.75, 1.75), texture=k)
        for k, mode in enumerate(WRAPS)
    ]
    w, h = res
    expected = np.zeros((h, w, 3))
    for py in range(h):
        for px in range(w):
            k, s, t = px // 8, ((px % 8) + 0.5) / 8, 1 - (py + 0.5) / 8
            tex = textures[k]
            expected[py, px] = texture_lookup(tex.pixels, tex.wrap_s, tex.wrap_t, -0.75 + 2.5 * s, -0.75 + 2.5 * t)
    return scene(res, meshes, [distant()], textures), expected * IRRADIANCE / np.pi


@pytest.mark.parametrize("backend", BACKENDS)
def test_each_wrap_mode_gives_the_defined_image(tmp_path, backend):
    """Deterministic shading (a delta light at normal incidence): every pixel is albedo E / pi,
    to float rounding; wrong orientation or a wrong wrap mode moves whole texels (>= 0.03 apart)."""
    sc, expected = wrap_scene()
    rgb, _ = render(backend, sc, tmp_path, spp=1)
    np.testing.assert_allclose(rgb, expected, rtol=2e-4, atol=2e-5)


def corner_scene() -> tuple[Scene, np.ndarray]:
    """A quad of two triangles with corner colours times a clamp texture, under the distant light."""
    rng = np.random.default_rng(11)
    res = (16, 16)
    corners = np.array([[1.0, 0.2, 0.1], [0.1, 1.0, 0.2], [0.2, 0.1, 1.0], [0.9, 0.9, 0.3]])
    tex = texture_image(rng, 4, 4, "clamp", "clamp")
    m = quad("/corners", -1, 1, -1, 1, uv0=(0, 0), uv1=(1, 1), texture=0, corners=corners)
    X, Y = hit_points(res)
    s, t = (X + 1) / 2, (Y + 1) / 2  # local coordinates in the quad, (0, 0) at BL
    expected = np.zeros((res[1], res[0], 3))
    for j in range(res[1]):
        for i in range(res[0]):
            a, b = s[j, i], t[j, i]
            # (BL, BR, TR) below the diagonal s = t, (BL, TR, TL) above it.
            tri, bary = (0, (1 - a, a - b, b)) if b <= a else (1, (1 - b, a, b - a))
            expected[j, i] = surface_albedo(
                m.albedo, m.corner_albedo[tri], m.uvs[tri], (tex.pixels, tex.wrap_s, tex.wrap_t), bary
            )
    return scene(res, [m], [distant()], [tex]), expected * IRRADIANCE / np.pi


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("method", ["reference", "restir"])
def test_corner_colours_times_texture(tmp_path, backend, method):
    """Barycentric corner colours x texture, by Mitsuba's own integrator (reference: vertex_color
    attribute x bitmap) and by every backend's G-buffer (restir). One delta light, one candidate
    that is always visible: restir's estimate is exact too."""
    sc, expected = corner_scene()
    rgb, _ = render(backend, sc, tmp_path, method=method, spp=1)
    np.testing.assert_allclose(rgb, expected, rtol=5e-4, atol=5e-5)


# ---- the backends against each other


def test_three_backends_agree_on_the_textured_scene(tmp_path):
    """Per-block Z-test (8 x 8 blocks... here 4 x 4 of a 24 x 16 image) of each backend's
    reference against Embree's, the variance both references' var channels."""
    sc = textured_scene()
    e_rgb, e_var = render("embree", sc, tmp_path, spp=32, seed=11)
    for backend in ("vulkan", "mitsuba"):
        rgb, var = render(backend, sc, tmp_path, spp=32, seed=12)
        for c in range(3):
            z = block_ztest(rgb[..., c][None], e_rgb[..., c], var[..., c] + e_var[..., c], block=4, alpha=0.01)
            assert z.passed_fraction >= 0.95, (backend, c, z.passed_fraction, z.worst)


def test_vulkan_ray_query_traversal_reads_the_same_albedo(tmp_path):
    """The ray-query build of the G-buffer pass (the second lavapipe) on the wrap-mode scene."""
    if not RAY_QUERY_LAVAPIPE_ICD.exists():
        pytest.fail(f"{RAY_QUERY_LAVAPIPE_ICD} is missing: `make setup` unpacks it")
    import os

    sc, expected = wrap_scene()
    env = {**os.environ, "VK_ICD_FILENAMES": str(RAY_QUERY_LAVAPIPE_ICD)}
    folder, out = tmp_path / "scene", tmp_path / "out"
    interchange.write(sc, folder)
    p = subprocess.run(
        [
            str(require("vulkan").binary()),
            "--scene",
            str(folder),
            "--method",
            "reference",
            "--out",
            str(out),
            "--spp",
            "1",
            "--traversal",
            "ray-query",
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    assert json.loads((out / "render.json").read_text())["traversal"] == "ray-query"
    np.testing.assert_allclose(read_exr(out / "frame_0000.exr").rgb, expected, rtol=2e-4, atol=2e-5)


def vpl_scene(textured: bool) -> Scene:
    """A wall beside the lit quad reflects light onto it through VPLs: its albedo is 0.3 either
    as a constant or as constant 1 x a 1 x 1 texture of 0.3."""
    floor = quad("/quad", -1.5, 1.5, -1, 1, albedo=(0.8, 0.8, 0.8))
    positions = np.array([[1.5, -1, -2], [1.5, -1, -0.5], [1.5, 1, -0.5], [1.5, 1, -2]], np.float32)
    indices = np.array([[0, 1, 2], [0, 2, 3]], np.uint32)
    wall = Mesh(
        "/wall",
        positions,
        indices,
        np.eye(4)[None],
        np.full(3, 1.0 if textured else 0.3),
        np.zeros(3),
        uvs=np.full((2, 3, 2), 0.5, np.float32) if textured else None,
        albedo_texture=0 if textured else None,
    )
    tex = [Texture("/grey.png", np.full((1, 1, 3), 0.3, np.float32), "clamp", "clamp")] if textured else []
    sc = scene((12, 8), [floor, wall], [rect_light()], tex)
    sc.vpl = VplRequest(count=64, clamp=10.0)
    return sc


@pytest.mark.parametrize("backend", BACKENDS)
def test_vpls_take_the_textured_albedo(tmp_path, backend):
    """Instant radiosity's first bounce reflects the surface's shading albedo: a wall of texture
    0.3 deposits the same VPLs as a wall of constant albedo 0.3 (same seed: the same light paths),
    so the images agree to float rounding; with the constant albedo (1) read instead they would
    differ by the wall's whole indirect share."""
    a, _ = render(backend, vpl_scene(True), tmp_path / "a", spp=4, seed=2)
    b, _ = render(backend, vpl_scene(False), tmp_path / "b", spp=4, seed=2)
    np.testing.assert_allclose(a, b, rtol=1e-4, atol=1e-6)


def test_mitsuba_reference_refuses_per_axis_wrap_it_cannot_express():
    """Mitsuba's bitmap has one wrap mode for both axes: repeat on s with black on t has no
    exact counterpart, so the reference refuses it naming the texture (README); the passes, which
    read albedo.py's lookup, render it (checked against the definition on one pixel row)."""
    sc, _ = wrap_scene()
    sc.textures[0].wrap_t = "black"
    with pytest.raises(ValueError, match=r"/tex_repeat_repeat.png: wrap_s 'repeat' with wrap_t 'black'"):
        mitsuba(sc, "reference", spp=1)
    rgb, _ = mitsuba(sc, "restir", seed=1)
    t = sc.textures[0]
    row = [
        texture_lookup(t.pixels, t.wrap_s, t.wrap_t, -0.75 + 2.5 * (px + 0.5) / 8, -0.75 + 2.5 * (1 - 0.5 / 8))
        for px in range(8)
    ]
    np.testing.assert_allclose(rgb[0, :8], np.array(row) * IRRADIANCE / np.pi, rtol=5e-4, atol=5e-5)


def test_schema_lists_what_the_writer_writes(tmp_path):
    """docs/interchange.schema.json names the keys the writer emits (header, mesh, texture) and
    the wrap modes of the IR, so the document cannot drift from the format."""
    from core.ir import WRAP_MODES

    schema = json.loads((Path(__file__).parents[1] / "docs" / "interchange.schema.json").read_text())
    header = interchange.write(textured_scene(), tmp_path)
    assert set(schema["required"]) == set(header) and schema["properties"]["version"]["const"] == interchange.VERSION
    assert set(schema["properties"]["meshes"]["items"]["required"]) == set(header["meshes"][0])
    assert set(schema["properties"]["textures"]["items"]["required"]) == set(header["textures"][0])
    assert tuple(schema["$defs"]["wrap"]["enum"]) == WRAP_MODES
