"""How a PointInstancer of many small instances loads and renders: `python bench/instances.py [N]`.

Generates (once, in a temporary folder) a stage of N (default 100k) boxes of 12 triangles on a
floor under a rect light, one PointInstancer of one prototype, then times, medians of three runs:
pipeline.usd.loader.load_scene, the interchange write (and its scene.bin size, against the
bytes the same boxes take as copied triangles), and one 48x36 frame of `restir` through the
Embree plugin (instanced) and the Vulkan plugin (copies on load), process start included.
Prints one Markdown table row.
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from pxr import Gf, Usd, UsdGeom, UsdLux, UsdRender, Vt

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from core import interchange  # noqa: E402
from pipeline.job_scene import attach_interchange  # noqa: E402
from pipeline.usd.loader import load_scene  # noqa: E402
from renderers.base import Job  # noqa: E402
from renderers.registry import get  # noqa: E402

BOX = [(x, y, z) for z in (-1, 1) for y in (0, 2) for x in (-1, 1)]
FACES = [0, 2, 3, 1, 4, 5, 7, 6, 0, 1, 5, 4, 2, 6, 7, 3, 0, 4, 6, 2, 1, 3, 7, 5]


def make_stage(path: Path, n: int) -> None:
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdRender.Settings.Define(stage, "/Render/Settings").GetResolutionAttr().Set(Gf.Vec2i(48, 36))
    cam = UsdGeom.Camera.Define(stage, "/World/Cam")
    cam.AddTranslateOp().Set(Gf.Vec3d(0, 1.5, 3))
    cam.AddRotateXOp().Set(-25.0)
    floor = UsdGeom.Mesh.Define(stage, "/World/Floor")
    floor.GetPointsAttr().Set([(-2, 0, 2), (2, 0, 2), (2, 0, -2), (-2, 0, -2)])
    floor.GetFaceVertexCountsAttr().Set([4])
    floor.GetFaceVertexIndicesAttr().Set([0, 1, 2, 3])
    light = UsdLux.RectLight.Define(stage, "/World/Light")
    light.AddTranslateOp().Set(Gf.Vec3d(0, 2, 0))
    light.AddRotateXOp().Set(-90.0)
    light.GetIntensityAttr().Set(20.0)
    pi = UsdGeom.PointInstancer.Define(stage, "/World/Scatter")
    box = UsdGeom.Mesh.Define(stage, "/World/Scatter/Protos/Box")
    box.GetPointsAttr().Set([(0.002 * x, 0.002 * y, 0.002 * z) for x, y, z in BOX])
    box.GetFaceVertexCountsAttr().Set([4] * 6)
    box.GetFaceVertexIndicesAttr().Set(FACES)
    pi.GetPrototypesRel().SetTargets([box.GetPath()])
    rng = np.random.default_rng(0)
    pi.GetProtoIndicesAttr().Set(Vt.IntArray.FromNumpy(np.zeros(n, np.int32)))
    pts = np.c_[rng.uniform(-1.9, 1.9, n), np.zeros(n), rng.uniform(-1.9, 1.9, n)].astype(np.float32)
    pi.GetPositionsAttr().Set(Vt.Vec3fArray.FromNumpy(pts))
    stage.GetRootLayer().Save()


def median_seconds(fn, runs: int = 3) -> float:
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 100_000
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        stage = tmp / "instances.usda"
        make_stage(stage, n)
        load = median_seconds(lambda: load_scene(stage))
        scene = load_scene(stage)
        write = median_seconds(lambda: interchange.write(scene, tmp / "ic"))
        size = (tmp / "ic" / "scene.bin").stat().st_size
        proto = scene.prototypes[0]
        copied = n * (proto.positions.nbytes + proto.indices.nbytes)  # as baked copies' buffers
        renders = {}
        for backend in ("embree", "vulkan"):
            job = lambda b=backend: get(b).render(  # noqa: E731
                attach_interchange(
                    Job(
                        scene=str(stage),
                        backend=b,
                        method="restir",
                        out=str(tmp / b),
                        frames=1,
                        interchange=str(tmp / "ic"),
                    )
                )
            )
            renders[backend] = median_seconds(job)
        print(
            "| instances | load s | interchange write s | scene.bin MB (copied triangles MB) | embree frame s | vulkan frame s |"
        )
        print("|---|---|---|---|---|---|")
        print(
            f"| {n:,} | {load:.2f} | {write:.2f} | {size / 1e6:.1f} ({copied / 1e6:.1f}) "
            f"| {renders['embree']:.2f} | {renders['vulkan']:.2f} |"
        )


if __name__ == "__main__":
    main()
