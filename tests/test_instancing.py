"""PointInstancer prototypes instanced, not copied (Scene.prototypes + Scene.instances, the
interchange's `prototypes` and `instances`): Embree instances them (an RTCScene per prototype),
Vulkan and Mitsuba expand them to copies on load; every backend renders the image the same boxes
give as separate meshes, moving instances included, and 100k instances load and render."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest
from command_line import run_command
from render_helpers import require
from usd_builders import scattered_boxes

from core import interchange
from core.emitters import emitter_records, scene_bounds
from core.exr import read_exr
from core.instances import expand_instances
from pipeline.job_scene import attach_interchange
from pipeline.usd.loader import load_scene
from renderers.base import Job
from renderers.registry import get

RAY_QUERY = "vulkan-ray-query"
BACKENDS = ["embree", "vulkan", RAY_QUERY, "mitsuba"]


@pytest.fixture
def backend_env(monkeypatch):
    def use(backend: str) -> str:
        if backend == RAY_QUERY:
            from renderers.vulkan.plugin import RAY_QUERY_LAVAPIPE_ICD

            monkeypatch.setenv("VK_ICD_FILENAMES", str(RAY_QUERY_LAVAPIPE_ICD))
            monkeypatch.setenv("VISREUSE_VULKAN_TRAVERSAL", "ray-query")
            return "vulkan"
        return backend

    return use


def _boxes(tmp_path, n=12, seed=1, moving=True):
    """The same boxes as a PointInstancer and as separate meshes (half of them turned by 180
    degrees, exact in half precision), moving up by 5 cm between the two frames."""
    rng = np.random.default_rng(seed)
    positions = np.c_[rng.uniform(-0.8, 0.8, n), np.zeros(n), rng.uniform(-0.8, 0.8, n)]
    moved = positions + [0, 0.05, 0] if moving else None
    yaw = 180 * rng.integers(0, 2, n)
    return tuple(
        scattered_boxes(tmp_path / f"{kind}.usda", positions, instanced=kind == "instanced", moved=moved, yaw_deg=yaw)
        for kind in ("instanced", "copies")
    )


def _render(name: str, scene: str, method: str, out, frames=2, spp=16, seed=3):
    frames = 1 if method == "reference" else frames
    job = attach_interchange(
        Job(scene=scene, backend=name, method=method, out=str(out), frames=frames, spp=spp, seed=seed)
    )
    return get(name).render(job)


def test_the_loader_stores_each_prototype_once(tmp_path):
    instanced, copies = _boxes(tmp_path)
    scene = load_scene(instanced)
    assert [m.path for m in scene.meshes] == ["/World/Floor"]
    assert [m.path for m in scene.prototypes] == ["/World/Scatter/Protos/Box"]
    assert scene.prototypes[0].corner_albedo is not None  # displayColor per vertex, kept
    (table,) = scene.instances
    assert table.to_world.shape == (2, 12, 4, 4) and table.animated and scene.animated
    assert load_scene(instanced, strict=True).instances  # exact (a note): --strict renders it
    # the emitter records (a distant light's power follows the scene's bounds) are the copies'
    copied = load_scene(copies)
    for f in range(2):
        np.testing.assert_allclose(emitter_records(scene, f), emitter_records(copied, f), rtol=1e-6)
        assert scene_bounds(scene, f)[1][1] > 0.2  # the boxes' tops, not just the floor
    # expanded, it is the scene of separate meshes: the same world triangles, frame by frame
    separate = sorted(load_scene(copies).meshes[1:], key=lambda m: tuple(m.to_world[0, :3, 3]))
    expanded = sorted(expand_instances(scene).meshes[1:], key=lambda m: tuple(m.to_world[0, :3, 3]))
    for a, b in zip(separate, expanded, strict=True):
        np.testing.assert_allclose(a.to_world, b.to_world, atol=1e-6)
        np.testing.assert_array_equal(a.positions, b.positions)
        np.testing.assert_array_equal(a.corner_albedo, b.corner_albedo)


def test_interchange_round_trips_prototypes_and_instances(tmp_path):
    scene = load_scene(_boxes(tmp_path)[0])
    header = interchange.write(scene, tmp_path / "ic")
    assert header["version"] == 3 and len(header["prototypes"]) == 1
    assert header["buffers"][header["instances"][0]["to_world"]]["shape"] == [2, 12, 4, 4]
    back = interchange.read(tmp_path / "ic")
    np.testing.assert_array_equal(back.instances[0].prototype, scene.instances[0].prototype)
    np.testing.assert_array_equal(back.instances[0].to_world, scene.instances[0].to_world)
    np.testing.assert_array_equal(back.prototypes[0].corner_albedo, scene.prototypes[0].corner_albedo)
    assert interchange.scene_hash(back) == header["scene_hash"]


def test_the_native_reader_names_a_bad_instance_table(tmp_path):
    scene = load_scene(_boxes(tmp_path)[0])
    folder = tmp_path / "ic"
    header = interchange.write(scene, folder)
    header["instances"][0]["to_world"] = header["prototypes"][0]["to_world"]  # (2, 4, 4): no rows axis
    (folder / "scene.json").write_text(json.dumps(header))
    p = subprocess.run(
        [
            str(require("embree").binary()),
            "--scene",
            str(folder),
            "--method",
            "reference",
            "--out",
            str(tmp_path / "o"),
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode == 3 and "instances /World/Scatter: to_world must have shape" in p.stderr, p.stderr


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("method", ["restir", "reference"])
def test_instanced_and_copied_boxes_give_the_same_image(tmp_path, backend, backend_env, method):
    """The same seed on the same geometry gives the same random numbers: the images agree to
    float rounding. The instance transform (USD's PointInstancer maths) and the copies' xform ops
    (XformCache) differ in the last bits, and Embree traverses an instance in its object space, so
    a hit point moves by ~1e-7 relative; that changes a pixel only where a shadow ray grazes an
    edge (observed: 1-2 of 1728 pixels, by < 3e-4). Pinned: the image means agree to 1e-4
    relative, and at most 1% of the pixels differ by more than 1e-4 (a lit pixel is ~0.01-0.1)."""
    name = backend_env(backend)
    instanced, copies = _boxes(tmp_path)
    a = _render(name, instanced, method, tmp_path / "a")
    b = _render(name, copies, method, tmp_path / "b")
    assert backend != RAY_QUERY or a.record["traversal"] == "ray-query"
    for fa, fb in zip(a.frames, b.frames, strict=True):
        x, y = read_exr(fa).rgb.astype(np.float64), read_exr(fb).rgb.astype(np.float64)
        assert x.mean() > 1e-3  # the boxes are lit
        assert abs(x.mean() - y.mean()) <= 1e-4 * y.mean()
        assert (np.abs(x - y) > 1e-4).mean() <= 0.01
    kinds = {r["kind"] for r in a.record["approximations"]}
    assert "point instancer (instanced)" in kinds
    copied = {"embree": None, "mitsuba": "mitsuba", "vulkan": "vulkan bvh-compute", RAY_QUERY: "vulkan ray-query"}
    assert {k for k in kinds if k.endswith("instances expanded to copies")} == (
        {f"{copied[backend]}: instances expanded to copies"} if copied[backend] else set()
    )


def test_scenes_check_lists_what_each_backend_instances(tmp_path, capsys):
    instanced, _ = _boxes(tmp_path, moving=False)
    assert run_command("scenes", "check", instanced) == 0
    out = capsys.readouterr().out
    assert "note: point instancer (instanced) x12 (/World/Scatter)" in out
    assert (
        "instancing: 12 instance(s) of 1 prototype mesh(es) in 1 table(s): embree instanced; mitsuba, vulkan copies"
        in out
    )


def test_a_hundred_thousand_instances_load_as_one_prototype(tmp_path):
    """No per-instance Python: 100k rows are one (1, 100000, 4, 4) table and one prototype, and
    the interchange holds the prototype once (its scene.bin is the table plus a few KB)."""
    n = 100_000
    rng = np.random.default_rng(5)
    path = scattered_boxes(
        tmp_path / "many.usda",
        np.c_[rng.uniform(-1, 1, n), np.zeros(n), rng.uniform(-1, 1, n)],
        instanced=True,
        half=0.002,
    )
    scene = load_scene(path)
    assert len(scene.prototypes) == 1 and len(scene.meshes) == 1
    (table,) = scene.instances
    assert table.to_world.shape == (1, n, 4, 4)
    interchange.write(scene, tmp_path / "ic")
    table_bytes = n * 16 * 8 + n * 4
    assert (tmp_path / "ic" / "scene.bin").stat().st_size < table_bytes + 100_000


def _textured_instances():
    """IR level: a textured quad prototype (uvs, a mirror/black-wrapped texture) placed three
    times facing a camera at the origin, under a distant light of irradiance 2 along -Z: each
    pixel is albedo(uv) * 2 / pi, noise-free (one unoccluded light sample)."""
    from core.ir import Camera, Instances, Light, Mesh, Scene, Texture

    rng = np.random.default_rng(2)
    positions = np.array([[-0.5, -0.4, 0], [0.5, -0.4, 0], [0.5, 0.4, 0], [-0.5, 0.4, 0]], np.float32)
    indices = np.array([[0, 1, 2], [0, 2, 3]], np.uint32)
    uvs = np.array([[-0.5, -0.2], [1.5, -0.2], [1.5, 1.3], [-0.5, 1.3]], np.float32)[indices]
    proto = Mesh(
        "/Protos/Card", positions, indices, np.eye(4)[None], np.ones(3), np.zeros(3), uvs=uvs, albedo_texture=0
    )
    xf = np.broadcast_to(np.eye(4), (1, 3, 4, 4)).copy()
    xf[0, :, :3, 3] = [[-1.1, 0.3, -2.5], [0.0, -0.2, -2.0], [1.0, 0.4, -3.0]]
    xf[0, 2, :2, :2] = [[-1, 0], [0, -1]]  # the third turned by 180 degrees about z
    texture = Texture("/card.png", rng.uniform(0.1, 1.0, (5, 7, 3)).astype(np.float32), "mirror", "black")
    camera = Camera("/cam", np.eye(4)[None], 0.5, 0.01, 100.0)
    sun = Light("/sun", "distant", np.eye(4)[None], np.full(3, 2.0))
    return Scene(
        "test:instances",
        (64, 48),
        1,
        24.0,
        camera,
        [],
        [sun],
        textures=[texture],
        prototypes=[proto],
        instances=[Instances("/Scatter", np.zeros(3, np.int64), xf)],
    )


def _native(backend: str, scene, folder):
    interchange.write(scene, folder)
    out = folder.parent / f"{folder.name}-out"
    cmd = [
        str(require(backend).binary()),
        "--scene",
        str(folder),
        "--method",
        "reference",
        "--out",
        str(out),
        "--spp",
        "1",
        "--frames",
        "1",
    ]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    return read_exr(out / "frame_0000.exr").rgb.astype(np.float64)


def test_textured_prototype_instances_shade_as_their_copies(tmp_path):
    """uvs and a texture reach every instance through its prototype: Embree's instanced image
    equals the image of the expanded copies (noise-free: equal to float rounding of the hit
    point, 1e-5 relative; observed bit-identical), and the Vulkan binary's (it expands the table
    itself) equals Embree's but at silhouette pixels (<= 1%), where the two traversals' hits may
    differ (observed: none)."""
    scene = _textured_instances()
    instanced = _native("embree", scene, tmp_path / "instanced")
    copied = _native("embree", expand_instances(scene), tmp_path / "copied")
    lit = instanced.max(axis=2) > 0
    assert 0.05 < lit.mean() < 0.9 and np.unique(instanced[lit].round(4), axis=0).shape[0] > 20  # textured
    np.testing.assert_allclose(instanced, copied, rtol=1e-5, atol=1e-7)
    vulkan = _native("vulkan", scene, tmp_path / "vulkan")
    assert (np.abs(vulkan - instanced) > 1e-4).any(axis=2).mean() <= 0.01
