"""A deforming occluder (Mesh.points_per_frame) on every backend: frame k of the deforming scene
equals a static scene with the mesh baked at frame k's pose, and the backends agree on it.

Scenes at the IR level: a camera at the origin looking down -Z, a background quad at z = -3 and
an occluder quad at z = -2 whose right edge stretches and whose top-right corner rises frame by
frame (not a rigid motion: only two of its points move), so its shadow on the background changes.
"""

from __future__ import annotations

import copy
import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from render_helpers import require

from core import interchange
from core.exr import read_exr
from core.ir import Camera, Light, Mesh, Scene
from pipeline.metrics.ztest import block_ztest
from renderers.vulkan.plugin import RAY_QUERY_LAVAPIPE_ICD

FRAMES = 3
RES = (24, 16)
BACKENDS = ("embree", "vulkan", "mitsuba")


def _quad(path, corners, albedo) -> Mesh:
    return Mesh(
        path,
        np.asarray(corners, np.float32),
        np.array([[0, 1, 2], [0, 2, 3]], np.uint32),
        np.repeat(np.eye(4)[None], FRAMES, 0),
        np.asarray(albedo, float),
        np.zeros(3),
    )


def occluder_points(k: int) -> np.ndarray:
    """The occluder's corners BL, BR, TR, TL at frame k."""
    return np.array(
        [[-0.6, -0.5, -2], [0.1 + 0.3 * k, -0.5, -2], [0.1 + 0.3 * k, 0.5 + 0.2 * k, -2], [-0.6, 0.5, -2]], np.float32
    )


def distant_light() -> Light:
    """Irradiance 2 from the direction (1, 1, 2)/|.| (delta: noise-free, exact shading and shadows)."""
    to_light = np.array([1.0, 1.0, 2.0]) / np.sqrt(6.0)
    x = np.cross([0.0, 1.0, 0.0], to_light)
    x /= np.linalg.norm(x)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2] = x, np.cross(to_light, x), to_light  # local +Z: towards the light
    return Light("/sun", "distant", np.repeat(m[None], FRAMES, 0), np.full(3, 2.0))


def rect_light() -> Light:
    m = np.eye(4)
    m[:3, 3] = (1.0, 1.5, 1.0)  # behind and above the camera, emitting along -Z: soft shadows
    return Light("/rect", "rect", np.repeat(m[None], FRAMES, 0), np.full(3, 3.0), width=2.0, height=2.0)


def deforming_scene(light: Light) -> Scene:
    back = _quad("/back", [[-4, -3, -3], [4, -3, -3], [4, 3, -3], [-4, 3, -3]], (0.8, 0.7, 0.6))
    occ = _quad("/occluder", occluder_points(0), (0.3, 0.5, 0.9))
    occ.points_per_frame = np.stack([occluder_points(k) for k in range(FRAMES)])
    cam = Camera("/cam", np.repeat(np.eye(4)[None], FRAMES, 0), 0.5, 0.01, 100.0)
    return Scene("test:deform", RES, FRAMES, 24.0, cam, [back, occ], [light])


def baked_scene(light: Light, k: int) -> Scene:
    """The same scene, one frame, the occluder's points baked at frame k (a rigid, static mesh)."""
    sc = deforming_scene(copy.deepcopy(light))
    one = lambda m: m[k : k + 1]  # noqa: E731
    for m in sc.meshes:
        m.positions, m.points_per_frame, m.to_world = m.local_positions(k).copy(), None, one(m.to_world)
    sc.camera.to_world = one(sc.camera.to_world)
    for light_ in sc.lights:
        light_.to_world = one(light_.to_world)
    sc.frames = 1
    return sc


def render_frame(backend: str, sc: Scene, k: int, tmp: Path, method="reference", spp=1, seed=1, ray_query=False):
    """(rgb, var) of frame k of sc, the frames before it rendered too (temporal methods reuse them).
    ray_query: Vulkan's ray-query traversal on the second lavapipe (bottom levels rebuilt)."""
    if backend == "mitsuba":
        require("mitsuba")
        if method == "reference":
            from renderers.mitsuba.reference import render_reference

            rgb, var, *_ = render_reference(sc, k, spp, seed, k)
            return np.asarray(rgb, np.float64), np.asarray(var, np.float64)
        from core.params import parse_sets
        from renderers.mitsuba.passes import FrameLoop

        loop = FrameLoop(sc, method, parse_sets({}), seed)
        for f in range(k + 1):
            img, _, _ = loop.render_frame(f)
        return np.asarray(img["rgb"], np.float64), None
    folder = tmp / f"{backend}-{sc.frames}-{method}"
    interchange.write(sc, folder / "scene")
    cmd = [str(require(backend).binary()), "--scene", str(folder / "scene"), "--method", method]
    cmd += ["--out", str(folder / "out"), "--spp", str(spp), "--seed", str(seed), "--frames", str(k + 1)]
    env = None
    if ray_query:
        if not RAY_QUERY_LAVAPIPE_ICD.exists():
            pytest.fail(f"{RAY_QUERY_LAVAPIPE_ICD} is missing: `make setup` unpacks it")
        cmd += ["--traversal", "ray-query"]
        env = {**os.environ, "VK_ICD_FILENAMES": str(RAY_QUERY_LAVAPIPE_ICD)}
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env)
    assert p.returncode == 0, p.stderr
    if ray_query:
        assert json.loads((folder / "out" / "render.json").read_text())["traversal"] == "ray-query"
    frame = read_exr(folder / "out" / f"frame_{k:04d}.exr")
    return frame.rgb.astype(np.float64), None if frame.var is None else frame.var.astype(np.float64)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("method", ["reference", "restir"])
def test_deforming_occluder_at_frame_k_equals_the_baked_pose(tmp_path, backend, method):
    """One delta light: every pixel is albedo E cos / pi or 0 (shadowed), deterministic, so frame
    k of the deforming scene must equal the baked scene to float rounding on each backend (restir
    too: one candidate, always the same light, its visibility traced in the current frame).
    The shadow moves between frames (checked), so a backend that kept frame 0's points fails."""
    light = distant_light()
    sc = deforming_scene(light)
    images = []
    for k in (1, FRAMES - 1):
        rgb, _ = render_frame(backend, sc, k, tmp_path / f"d{k}", method)
        baked, _ = render_frame(backend, baked_scene(light, k), 0, tmp_path / f"b{k}", method)
        np.testing.assert_allclose(rgb, baked, rtol=1e-5, atol=1e-6)
        images.append(rgb)
    frame0, _ = render_frame(backend, baked_scene(light, 0), 0, tmp_path / "b0", method)
    assert np.abs(images[-1] - frame0).max() > 0.05 and np.abs(images[0] - images[-1]).max() > 0.05


@pytest.mark.parametrize("method", ["reference", "restir"])
def test_vulkan_ray_query_rebuilds_the_deforming_bottom_level(tmp_path, method):
    """The ray-query traversal keeps a bottom level per mesh: the deforming one's is rebuilt from
    the frame's points, so frame k equals the baked pose as on the compute traversal."""
    light = distant_light()
    sc, k = deforming_scene(light), FRAMES - 1
    rgb, _ = render_frame("vulkan", sc, k, tmp_path / "d", method, ray_query=True)
    baked, _ = render_frame("vulkan", baked_scene(light, k), 0, tmp_path / "b", method, ray_query=True)
    np.testing.assert_allclose(rgb, baked, rtol=1e-5, atol=1e-6)
    frame0, _ = render_frame("vulkan", baked_scene(light, 0), 0, tmp_path / "b0", method, ray_query=True)
    assert np.abs(rgb - frame0).max() > 0.05


def test_three_backends_agree_on_the_deforming_scene(tmp_path):
    """Soft shadows of the deforming occluder under a rect light at the last frame: each backend's
    reference against Embree's, per 4 x 4 block, Z-tested with the variance of both references'
    var channels (Sidak-corrected at 1%); and Embree's against its own baked pose the same way
    (independent noise: another frame index)."""
    light = rect_light()
    sc, k = deforming_scene(light), FRAMES - 1
    e_rgb, e_var = render_frame("embree", sc, k, tmp_path / "embree", spp=32, seed=11)
    b_rgb, b_var = render_frame("embree", baked_scene(light, k), 0, tmp_path / "baked", spp=32, seed=13)
    others = {"baked": (b_rgb, b_var)}
    for backend in ("vulkan", "mitsuba"):
        others[backend] = render_frame(backend, sc, k, tmp_path / backend, spp=32, seed=12)
    for name, (rgb, var) in others.items():
        for c in range(3):
            z = block_ztest(rgb[..., c][None], e_rgb[..., c], var[..., c] + e_var[..., c], block=4, alpha=0.01)
            assert z.passed_fraction >= 0.95, (name, c, z.passed_fraction, z.worst)


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda h: h["deforming_meshes"][0].update(mesh=7), "deforming_meshes: mesh 7 out of range"),
        (
            lambda h: h["buffers"][h["deforming_meshes"][0]["points"]].update(shape=[3, 2, 6]),
            "deforming_meshes: mesh /occluder points must have shape (frames, 4, 3)",
        ),
        (lambda h: h["deforming_meshes"].append(h["deforming_meshes"][0]), "mesh /occluder listed twice"),
    ],
    ids=["index", "shape", "twice"],
)
def test_native_reader_refuses_bad_deforming_meshes_naming_them(tmp_path, edit, message):
    folder = tmp_path / "scene"
    interchange.write(deforming_scene(distant_light()), folder)
    header = json.loads((folder / "scene.json").read_text())
    edit(header)
    (folder / "scene.json").write_text(json.dumps(header))
    cmd = [str(require("embree").binary()), "--scene", str(folder), "--method", "reference"]
    p = subprocess.run(cmd + ["--out", str(tmp_path / "out"), "--spp", "1"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 3 and message in p.stderr, p.stderr
