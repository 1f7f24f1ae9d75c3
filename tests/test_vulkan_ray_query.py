"""The Vulkan backend's two traversals behind one interface (shaders/trace.glsl): the host BVH
walked in the shaders ("bvh-compute", any device) and VK_KHR_ray_query against acceleration
structures the driver builds ("ray-query"). Debian 12's lavapipe has no ray query, so these tests
run on the set-up's second lavapipe, Mesa 25 from bookworm-backports (RAY_QUERY_LAVAPIPE_ICD),
which offers it. On one device and seed the two traversals find the same hits but for ties
(their triangle tests round differently), so they make the same decisions: the same rays per
pass and frame, the same images to float precision."""

from __future__ import annotations

import os
import subprocess

import numpy as np
import pytest
from render_helpers import native_run, require

from core import interchange
from pipeline.scenes_index import resolve
from pipeline.usd.loader import load_scene
from renderers.vulkan.plugin import RAY_QUERY_LAVAPIPE_ICD, VulkanRenderer

METHODS = ["restir", "bitterli2020", "wyman2021", "tokuyoshi2024", "tokuyoshi2024+bitterli2020", "tokuyoshi2024-rgb"]
RES = (64, 48)


@pytest.fixture(scope="module")
def rq_env():
    if not RAY_QUERY_LAVAPIPE_ICD.exists():
        pytest.fail(f"{RAY_QUERY_LAVAPIPE_ICD} is missing: `make setup` unpacks bookworm-backports' lavapipe there")
    return {**os.environ, "VK_ICD_FILENAMES": str(RAY_QUERY_LAVAPIPE_ICD)}


@pytest.fixture(scope="module")
def exe():
    return str(require("vulkan").binary())


@pytest.fixture(scope="module")
def run(render_cache, interchange_folder, exe, rq_env):
    """(traversal, scene, method, seed, frames, spp, extra, res) on the ray-query lavapipe -> (record, frames)."""

    def go(traversal, scene, method, seed=3, frames=3, spp=16, extra=(), res=RES):
        def make(out):
            record, frames_read = native_run(
                exe,
                interchange_folder(scene, res),
                method,
                out,
                *extra,
                env=rq_env,
                seed=seed,
                frames=frames,
                spp=spp,
                traversal=traversal,
            )
            assert record["traversal"] == traversal and record["traversal_requested"] == traversal
            return record, frames_read

        key = ("binary-ray-query-lavapipe", traversal, scene, method, seed, frames, spp, tuple(extra), res)
        return render_cache.get(key, make)

    return go


def test_devices_and_the_traversal_chosen(exe, rq_env):
    p = subprocess.run([exe, "--list-devices"], capture_output=True, text=True, env=rq_env)
    assert p.returncode == 0 and "ray query yes" in p.stdout, p.stdout + p.stderr
    # auto: ray query where offered
    p = subprocess.run([exe, "--selected"], capture_output=True, text=True, env=rq_env)
    assert p.returncode == 0 and p.stdout.strip().endswith("; ray-query"), p.stdout + p.stderr
    p = subprocess.run([exe, "--selected", "--traversal", "bvh-compute"], capture_output=True, text=True, env=rq_env)
    assert p.returncode == 0 and p.stdout.strip().endswith("; bvh-compute")
    p = subprocess.run([exe, "--selected", "--traversal", "sideways"], capture_output=True, text=True, env=rq_env)
    assert p.returncode == 2 and "sideways" in p.stderr


def test_asking_for_ray_query_where_the_device_lacks_it_names_the_device(exe, tmp_path):
    """Debian's own lavapipe (Mesa 22.3): no ray query. auto falls back to bvh-compute; asking
    for ray-query is a render failure (exit 4) naming the device and the missing extensions."""
    env = {k: v for k, v in os.environ.items() if k not in ("VK_ICD_FILENAMES", "VK_ADD_DRIVER_FILES")}
    listed = subprocess.run([exe, "--list-devices"], capture_output=True, text=True, env=env).stdout
    if "ray query yes" in listed:
        pytest.fail(f"expected the system's lavapipe without ray query here; it lists: {listed}")
    p = subprocess.run([exe, "--selected"], capture_output=True, text=True, env=env)
    assert p.returncode == 0 and p.stdout.strip().endswith("; bvh-compute")
    scene = tmp_path / "scene"
    interchange.write(load_scene(resolve("cornell"), resolution=RES), scene)
    p = subprocess.run(
        [exe, "--scene", str(scene), "--method", "restir", "--out", str(tmp_path / "o"), "--traversal", "ray-query"],
        capture_output=True,
        text=True,
        env=env,
    )
    assert p.returncode == 4 and "VK_KHR_ray_query" in p.stderr and "device 0" in p.stderr, p.stderr
    assert not (tmp_path / "o" / "render.json").exists()


def test_plugin_passes_the_traversal_and_keys_jobs_by_device_and_traversal(monkeypatch, rq_env):
    monkeypatch.setenv("VK_ICD_FILENAMES", rq_env["VK_ICD_FILENAMES"])
    monkeypatch.delenv("VISREUSE_VULKAN_TRAVERSAL", raising=False)
    auto = VulkanRenderer()
    assert auto.availability()[0] and auto.version().endswith("; ray-query"), auto.version()
    monkeypatch.setenv("VISREUSE_VULKAN_TRAVERSAL", "bvh-compute")
    forced = VulkanRenderer()
    assert forced.version().endswith("; bvh-compute") and "Mesa 25" in forced.version()
    assert forced.extra_arguments(None)[-2:] == ["--traversal", "bvh-compute"]
    monkeypatch.delenv("VK_ICD_FILENAMES")
    monkeypatch.setenv("VISREUSE_VULKAN_TRAVERSAL", "ray-query")
    ok, why = VulkanRenderer().availability()
    assert not ok and "VK_KHR_ray_query" in why
    monkeypatch.setenv("VISREUSE_VULKAN_TRAVERSAL", "sideways")
    ok, why = VulkanRenderer().availability()
    assert not ok and "--traversal sideways" in why


def assert_same_decisions(a, b, what, tie_share=0.0):
    """Equal ray counts per pass and frame, images equal to float precision: but for a share of
    ties (cornell, vpl_room: rays through the edge where two meshes meet)."""
    (ra, ia), (rb, ib) = a, b
    for ta, tb in zip(ra["timings"], rb["timings"]):
        for k, n in tb["rays"].items():
            assert abs(ta["rays"][k] - n) <= tie_share * max(n, 1), (what, ta["frame"], ta["rays"], tb["rays"])
        assert ta.get("light_path_rays", 0) == tb.get("light_path_rays", 0), what
    for fa, fb in zip(ia, ib):
        close = np.isclose(fa.rgb, fb.rgb, rtol=1e-4, atol=1e-6 * max(fb.rgb.max(), 1e-30)).all(axis=2)
        assert close.mean() >= 1.0 - tie_share, (what, 1 - close.mean())


def test_every_method_same_seed_same_rays_and_image_in_an_animated_scene(run):
    """moving_occluder: a mesh moves every frame, so the acceleration structures are rebuilt on
    the device every frame (a GPU timestamp "accel" each frame)."""
    for method in METHODS:
        rq = run("ray-query", "moving_occluder", method)
        assert all("accel" in t["ms"] for t in rq[0]["timings"])
        assert_same_decisions(rq, run("bvh-compute", "moving_occluder", method), method)


@pytest.mark.parametrize(
    "scene, method, tie_share",
    [("petit_coin", "reference", 0.0), ("cornell", "tokuyoshi2024", 0.005), ("vpl_room", "tokuyoshi2024", 0.005)],
)
def test_same_seed_same_rays_and_image_elsewhere(run, scene, method, tie_share):
    """The reference's camera and shadow rays; cornell's corners (ties); vpl_room's light paths,
    which trace closest hits through the structures in a submission of their own."""
    frames = 1 if method == "reference" else 2
    rq = run("ray-query", scene, method, frames=frames)
    assert_same_decisions(rq, run("bvh-compute", scene, method, frames=frames), f"{scene} {method}", tie_share)
    if scene == "vpl_room":
        assert all(t["light_path_rays"] > 0 for t in rq[0]["timings"])


@pytest.mark.parametrize("scene, method", [("moving_occluder", "tokuyoshi2024"), ("vpl_room", "restir")])
def test_validation_layer_reports_no_error_with_ray_query(run, scene, method):
    """Acceleration-structure builds, their barriers and descriptor under the Khronos layer;
    the raw-ray baseline's submission too."""
    record, _ = run("ray-query", scene, method, seed=1, frames=2, extra=("--validate", "--raw-ray-baseline"))
    assert all(t["raw_ray_ms"] > 0 for t in record["timings"])
    assert record["validation"]["enabled"] is True
    assert record["validation"]["errors"] == 0, record["validation"]["messages"]


def test_an_empty_top_level_misses_every_ray(tmp_path, exe, rq_env):
    """A scene without geometry: no bottom level, a top level of no instances; black, no rays."""
    from test_stability import empty_scene

    scene = tmp_path / "scene"
    interchange.write(load_scene(empty_scene(tmp_path), resolution=(32, 18)), scene)
    for method in ("tokuyoshi2024", "reference"):
        out = tmp_path / method
        record, frames = native_run(
            exe, scene, method, out, env=rq_env, frames=2, spp=8, traversal="ray-query", validate=True
        )
        assert record["validation"]["errors"] == 0
        assert all(t["shadow_rays"] == 0 for t in record["timings"])
        assert all(f.rgb.max() == 0 for f in frames)


def test_a_moving_box_beside_a_large_static_mesh(tmp_path, exe, rq_env):
    """Each frame updates only what moves: bvh-compute rebuilds the moving subtree of its split
    BVH, ray-query rewrites the moving mesh's triangles and its instance. Both must still agree
    frame by frame (rays per pass, images), as the full rebuilds did."""
    from pipeline.scaling.scenes import triangle_scene

    scene = tmp_path / "scene"
    interchange.write(load_scene(triangle_scene(tmp_path, 2000, (48, 27), moving=True), resolution=(48, 27)), scene)
    got = {}
    for traversal in ("bvh-compute", "ray-query"):
        got[traversal] = native_run(
            exe, scene, "tokuyoshi2024", tmp_path / traversal, env=rq_env, frames=5, seed=2, traversal=traversal
        )
    assert_same_decisions(got["ray-query"], got["bvh-compute"], "moving box")
    # ... and with Embree's, which updates only the moving mesh's geometry each frame too.
    assert_same_decisions(
        native_run(require("embree").binary(), scene, "tokuyoshi2024", tmp_path / "embree", frames=5, seed=2),
        got["bvh-compute"],
        "moving box, Embree",
        tie_share=0.005,
    )
    images = got["bvh-compute"][1]
    assert not np.array_equal(images[0].rgb, images[-1].rgb)  # the box did move
