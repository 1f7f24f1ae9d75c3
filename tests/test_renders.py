"""Every bundled scene on every backend (the Vulkan backend with both traversals), as Mitsuba 3's
test_renders.py: each image finite, non-negative and within a bound derived from the scene's
emitters, and each backend's reference agreeing with Embree's per block.

Kept cheap (16x12 pixels, 2 frames, low spp): every scene's reference on every backend, and
every method on one animated scene. The native binaries read one interchange folder a scene
(conftest.py); Mitsuba renders through its plugin."""

from __future__ import annotations

import functools
import json
import os
import subprocess

import numpy as np
import pytest
from render_helpers import require

from core.emitters import FIELDS, TYPE_CODE, emitter_records
from core.exr import read_exr
from core.features import features
from core.params import METHODS
from core.rec709 import REC709, luminance
from pipeline.camera_rays import primary_ray
from pipeline.job_scene import attach_interchange
from pipeline.metrics.ztest import block_ztest
from pipeline.scenes_index import bundled, resolve
from pipeline.usd.loader import load_scene
from renderers.base import Job
from renderers.vulkan.plugin import RAY_QUERY_LAVAPIPE_ICD

RES = (16, 12)
FRAMES = 2
SPP = 16  # the reference's samples a pixel (the methods take one a frame)
SCENES = [p.stem for p in bundled()]
METHOD_SCENE = "moving_occluder"  # animated: the temporal pass reuses across the two frames
# (backend plugin, traversal): the Vulkan backend's two ray paths on the ray-query lavapipe.
BACKENDS = {
    "embree": ("embree", None),
    "vulkan-bvh-compute": ("vulkan", "bvh-compute"),
    "vulkan-ray-query": ("vulkan", "ray-query"),
    "mitsuba": ("mitsuba", None),
}
# Mitsuba's first render of a scene compiles its kernels (seconds to minutes here): two scenes.
MITSUBA_SCENES = ("cornell", METHOD_SCENE)
CELLS = [(s, b, "reference") for s in SCENES for b in BACKENDS if b != "mitsuba" or s in MITSUBA_SCENES] + [
    (METHOD_SCENE, b, m) for b in BACKENDS for m in METHODS if m != "reference"
]
LUMA2 = REC709**2


@functools.cache
def scene_at(name: str):
    return load_scene(resolve(name), resolution=RES)


def render_frames(render_cache, interchange_folder, backend: str, scene: str, method: str) -> list:
    """The frames (core.exr.Frame) of one cell, rendered once a session."""
    plugin, traversal = BACKENDS[backend]
    renderer = require(plugin)
    if not features(scene_at(scene)) <= renderer.features:
        pytest.skip(f"{backend} does not render every feature of {scene}")
    frames = 1 if method == "reference" else FRAMES

    def make(out):
        if plugin == "mitsuba":
            job = attach_interchange(
                Job(
                    scene=str(resolve(scene)),
                    backend=plugin,
                    method=method,
                    out=str(out),
                    params={},
                    seed=7,
                    frames=frames,
                    spp=SPP,
                    resolution=RES,
                )
            )
            return [read_exr(f) for f in renderer.render(job).frames]
        env, extra = None, []
        if traversal is not None:
            env = {**os.environ, "VK_ICD_FILENAMES": str(RAY_QUERY_LAVAPIPE_ICD)}
            extra = ["--traversal", traversal]
        p = subprocess.run(
            [
                str(renderer.binary()),
                "--scene",
                str(interchange_folder(scene, RES)),
                "--method",
                method,
                "--out",
                str(out),
                "--seed",
                "7",
                "--frames",
                str(frames),
                "--spp",
                str(SPP),
                *extra,
            ],
            capture_output=True,
            text=True,
            env=env,
        )
        assert p.returncode == 0, f"{backend} {scene} {method}: {p.stderr}"
        record = json.loads((out / "render.json").read_text())
        if traversal is not None:
            assert record["traversal"] == traversal
        return [read_exr(out / f) for f in record["frame_files"]]

    return render_cache.get(("test_renders", backend, scene, method), make)


@functools.cache
def luminance_bound(scene_name: str) -> float:
    """An upper bound on the expected luminance of any pixel, from the emitters alone (a
    Lambertian surface of albedo <= 1 reflects albedo/pi of its irradiance E): an area emitter
    (or a dome) of radiance L gives E <= pi L, so a pixel (or the emitter seen directly) <= L; a
    distant light of irradiance E_d gives <= E_d/pi; a point light of intensity I gives
    <= I / (pi d^2), d its distance to the nearest triangle's plane (never more than the distance
    to the triangle). Instant radiosity adds one bounce whose surfaces are no brighter than the
    direct bound, so it at most doubles it. Every frame is bounded; the largest bound is used."""
    scene = scene_at(scene_name)
    planes = []
    for m in scene.meshes:
        for f in range(scene.frames):
            world = m.positions.astype(np.float64) @ m.to_world[f][:3, :3].T + m.to_world[f][:3, 3]
            tri = world[m.indices.astype(np.int64)]
            n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
            keep = np.linalg.norm(n, axis=1) > 0
            n = n[keep] / np.linalg.norm(n[keep], axis=1, keepdims=True)
            planes.append((n, np.einsum("ij,ij->i", n, tri[keep, 0])))
    bound = 0.0
    for frame in range(scene.frames):
        total = 0.0
        for r in emitter_records(scene, frame):
            lum = float(luminance(r[FIELDS["radiance"]]))
            kind = int(r[FIELDS["type"]])
            if kind == TYPE_CODE["point"]:
                p = r[FIELDS["p"]]
                d = min((np.abs(n @ p - c).min() for n, c in planes if len(c)), default=0.0)
                total += np.inf if d == 0 else lum / (np.pi * d * d)
            elif kind == TYPE_CODE["distant"]:
                solid_angle = float(r[FIELDS["measure"]])
                total += lum * (solid_angle if solid_angle > 0 else 1.0) / np.pi
            else:
                total += lum
        bound = max(bound, total)
    return 2 * bound if scene.vpl is not None else bound


@pytest.mark.parametrize("scene,backend,method", CELLS)
def test_render_is_finite_non_negative_and_bounded(render_cache, interchange_folder, scene, backend, method):
    frames = render_frames(render_cache, interchange_folder, backend, scene, method)
    bound = luminance_bound(scene)
    for i, f in enumerate(frames):
        assert np.isfinite(f.rgb).all(), f"frame {i}: {np.count_nonzero(~np.isfinite(f.rgb))} non-finite values"
        assert (f.rgb >= 0).all(), f"frame {i}: negative radiance {f.rgb.min()}"
        # The bound holds for a pixel's expectation; the image mean averages 192 estimates.
        mean = float(luminance(f.rgb).mean())
        assert mean <= bound, f"frame {i}: mean luminance {mean} above the scene's bound {bound}"


def silhouette_pixels(scene_name: str) -> np.ndarray:
    """(H, W) pixels with a 4-neighbour on another mesh or the background (frame 0): there two
    ray-triangle routines may disagree on which surface the pixel-centre ray hits."""
    scene = scene_at(scene_name)
    w, h = RES
    rays = [primary_ray(scene, 0, x, y) for y in range(h) for x in range(w)]
    o, d = np.array([r[0] for r in rays]), np.array([r[1] for r in rays])
    best, mesh_id = np.full(len(rays), np.inf), np.full(len(rays), -1)
    for k, m in enumerate(scene.meshes):
        world = m.positions.astype(np.float64) @ m.to_world[0][:3, :3].T + m.to_world[0][:3, 3]
        tri = world[m.indices.astype(np.int64)]
        e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]  # Moller-Trumbore, rays x triangles
        pv = np.cross(d[:, None], e2[None])
        det = np.einsum("rtk,tk->rt", pv, e1)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / det
            tv = o[:, None] - tri[None, :, 0]
            u = np.einsum("rtk,rtk->rt", tv, pv) * inv
            qv = np.cross(tv, e1[None])
            v = np.einsum("rk,rtk->rt", d, qv) * inv
            t = np.einsum("rtk,tk->rt", qv, e2) * inv
            hit = (np.abs(det) > 1e-12) & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 1e-6)
        t = np.where(hit, t, np.inf).min(axis=1)
        closer = t < best
        best, mesh_id = np.where(closer, t, best), np.where(closer, k, mesh_id)
    ids = mesh_id.reshape(h, w)
    pad = np.pad(ids, 1, mode="edge")
    edge = np.zeros_like(ids, dtype=bool)
    for dy, dx in ((-1, 0), (1, 0), (0, -1), (0, 1)):
        edge |= pad[1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w] != ids
    return edge


@pytest.mark.parametrize(
    "scene,backend",
    [(s, b) for s in SCENES for b in BACKENDS if b != "embree" and (b != "mitsuba" or s in MITSUBA_SCENES)],
)
def test_reference_agrees_with_embree_per_block(render_cache, interchange_folder, scene, backend):
    """4x4-pixel blocks of the two references' luminance differ by no more than their variances
    allow: Sidak over the blocks at a family-wise 1e-4 a cell, so the ~20 cells together stay
    below a 0.2% false-alarm chance. The var channels are each pixel mean's variance. Silhouette
    pixels take Embree's value (as in test_mitsuba_backend.py)."""
    ours = render_frames(render_cache, interchange_folder, backend, scene, "reference")[0]
    embree = render_frames(render_cache, interchange_folder, "embree", scene, "reference")[0]
    assert ours.var is not None and embree.var is not None
    keep = ~silhouette_pixels(scene)
    var = np.where(keep, ours.var @ LUMA2 + embree.var @ LUMA2, 0.0)
    le = luminance(embree.rgb)
    z = block_ztest(np.where(keep, luminance(ours.rgb), le)[None], le, var, block=4, alpha=1e-4)
    assert z.passed_fraction == 1.0, f"worst |z| {z.worst:.1f} over {z.blocks} blocks (threshold {z.threshold:.1f})"
