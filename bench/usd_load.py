"""How long a large real-world-style stage takes to load: `python bench/usd_load.py [TRIANGLES]`.

Generates (once, in a temporary folder) a binary .usdc stage of a quad grid of TRIANGLES/2 quads
(default 1M triangles), 20k non-planar hexagons, and an emissive mesh of 5k triangles, then
times pipeline.usd.loader.load_scene and the emitter records (core.emitters), medians of
three runs each. Prints one Markdown table row.
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdShade, Vt

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from core.emitters import emitter_records  # noqa: E402
from pipeline.usd.loader import load_scene  # noqa: E402


def _mesh(stage, path, points, counts, indices):
    m = UsdGeom.Mesh.Define(stage, path)
    m.GetPointsAttr().Set(Vt.Vec3fArray.FromNumpy(points.astype(np.float32)))
    m.GetFaceVertexCountsAttr().Set(Vt.IntArray.FromNumpy(counts.astype(np.int32)))
    m.GetFaceVertexIndicesAttr().Set(Vt.IntArray.FromNumpy(indices.astype(np.int32)))
    return m


def make_stage(path: Path, triangles: int) -> None:
    stage = Usd.Stage.CreateNew(str(path))
    side = int(np.sqrt(triangles / 2))
    y, x = np.mgrid[: side + 1, : side + 1]
    points = np.stack([x.ravel() / side, np.zeros(x.size), -y.ravel() / side], 1)
    i = (y[:-1, :-1] * (side + 1) + x[:-1, :-1]).ravel()
    quads = np.stack([i, i + 1, i + side + 2, i + side + 1], 1).ravel()
    _mesh(stage, "/World/Grid", points, np.full(side * side, 4), quads)
    rng = np.random.default_rng(0)
    hexes = 20000
    a = np.linspace(0, 2 * np.pi, 7)[:-1]
    ring = np.stack([np.cos(a), 0.05 * (np.arange(6) % 2), np.sin(a)], 1) * 0.01
    hex_points = (ring[None] + rng.uniform(0, 1, (hexes, 1, 3))).reshape(-1, 3)
    _mesh(stage, "/World/Hexes", hex_points, np.full(hexes, 6), np.arange(hexes * 6))
    emitters = 5000
    tri = rng.uniform(0, 1, (emitters, 1, 3)) + rng.uniform(-0.01, 0.01, (emitters, 3, 3)) + [0, 1, 0]
    glow = _mesh(stage, "/World/Glow", tri.reshape(-1, 3), np.full(emitters, 3), np.arange(3 * emitters))
    mat = UsdShade.Material.Define(stage, "/World/Looks/Glow")
    shader = UsdShade.Shader.Define(stage, "/World/Looks/Glow/S")
    shader.CreateIdAttr("UsdPreviewSurface")
    shader.CreateInput("emissiveColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(1, 1, 1))
    mat.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
    UsdShade.MaterialBindingAPI.Apply(glow.GetPrim()).Bind(mat)
    cam = UsdGeom.Camera.Define(stage, "/World/Cam")
    cam.AddTranslateOp().Set(Gf.Vec3d(0.5, 2, 2))
    UsdLux.DistantLight.Define(stage, "/World/Sun")
    stage.GetRootLayer().Save()


def _median_seconds(fn, repeats: int = 3) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def main(triangles: int) -> None:
    with tempfile.TemporaryDirectory(prefix="visreuse-bench-") as tmp:
        path = Path(tmp) / "big.usdc"
        make_stage(path, triangles)
        load_s, scene = _median_seconds(lambda: load_scene(path))
        emit_s, records = _median_seconds(lambda: emitter_records(scene, 0))
    total = sum(len(m.indices) for m in scene.meshes)
    print("| triangles | emissive triangles | load_scene s | emitter records s |")
    print("|---|---|---|---|")
    print(f"| {total} | {len(records) - 1} | {load_s:.2f} | {emit_s:.3f} |")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 1_000_000)
