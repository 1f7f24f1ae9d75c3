"""The scaling suites: what grows in each (lights, triangles, triangles beside a moving mesh,
pixels, backend) and the sizes.
`run_suites` yields result rows as they are measured (repeats interleaved), each tagged with its
suite, x value and repeat; `aggregate` reduces them to medians with intervals."""

from __future__ import annotations

import shutil
import statistics
import tempfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from functools import partial
from pathlib import Path

from pipeline.analysis.timing import interleaved, median_interval
from renderers.registry import renderers

from .measure import measure
from .scenes import light_scene, triangle_scene

METHOD = "tokuyoshi2024"
SHADOW_SCENE = "petit_coin"


@dataclass(frozen=True)
class Sizes:
    lights: tuple[int, ...]
    triangles: tuple[int, ...]
    resolutions: tuple[tuple[int, int], ...]
    scene_resolution: tuple[int, int]  # for the lights and triangles suites
    backend_resolution: tuple[int, int]  # small: lavapipe renders on the CPU
    frames: int


FULL = Sizes(
    (10, 100, 1000, 10000, 100000),
    (1000, 10000, 100000, 1000000),
    ((160, 90), (320, 180), (640, 360), (1280, 720)),
    (320, 180),
    (96, 54),
    6,
)
QUICK = Sizes((10, 100), (1000,), ((24, 16), (48, 27)), (32, 18), (24, 16), 3)


def available_backends() -> list[str]:
    return [n for n, r in renderers().items() if r.availability()[0]]


def cases(sizes: Sizes, backends: list[str], tmp: Path) -> list[tuple[dict, Callable[[Path], dict]]]:
    """(tag, measure(out folder) -> row) of every measurement, in suite order."""
    from pipeline.scenes_index import resolve

    out: list[tuple[dict, Callable[[Path], dict]]] = []
    for n in sizes.lights:
        scene = light_scene(tmp, n, sizes.scene_resolution)
        out.append(
            (
                {"suite": "lights", "x": n, "scene": f"lights_{n}"},
                partial(measure, scene, "embree", METHOD, sizes.scene_resolution, sizes.frames),
            )
        )
    for suite, moving in (("triangles", False), ("moving", True)):
        # moving: a box beside n static triangles, what each frame pays to follow it.
        for n in sizes.triangles:
            scene = triangle_scene(tmp, n, sizes.scene_resolution, moving=moving)
            out.append(
                (
                    {"suite": suite, "x": n, "scene": f"{suite}_{n}"},
                    partial(measure, scene, "embree", METHOD, sizes.scene_resolution, sizes.frames),
                )
            )
    shadow = resolve(SHADOW_SCENE)
    for w, h in sizes.resolutions:
        out.append(
            (
                {"suite": "resolution", "x": w * h, "scene": SHADOW_SCENE},
                partial(measure, shadow, "embree", METHOD, (w, h), sizes.frames),
            )
        )
    bw, bh = sizes.backend_resolution
    for b in backends:
        out.append(
            (
                {"suite": "backends", "x": bw * bh, "scene": SHADOW_SCENE},
                partial(measure, shadow, b, METHOD, sizes.backend_resolution, sizes.frames),
            )
        )
    return out


def run_suites(sizes: Sizes, backends: list[str], work: Path | None = None, repeats: int = 1) -> Iterator[dict]:
    """Every measurement `repeats` times, interleaved (A B C A B C ...), each row tagged with its
    suite, x and repeat as it is measured; `aggregate` turns them into one row a case."""
    with tempfile.TemporaryDirectory(dir=work) as tmp_name:
        tmp = Path(tmp_name)
        measurements = cases(sizes, backends, tmp)
        for r, (i, (tag, run)) in interleaved(list(enumerate(measurements)), repeats):
            out = tmp / f"m{i}-r{r}"
            yield {**tag, "repeat": r, **run(out)}
            shutil.rmtree(out, ignore_errors=True)


def aggregate(rows: list[dict]) -> list[dict]:
    """One row per case: the median over its repeats of every figure; ms_frame the median of
    every steady frame of every repeat, with its 95% interval (ms_frame_lo / _hi) and `noisy`
    when that is wider than 10% of it (pipeline.analysis.timing)."""
    groups: dict[tuple, list[dict]] = {}
    for row in rows:
        groups.setdefault((row["suite"], row["x"], row["scene"], row["backend"]), []).append(row)
    out = []
    for group in groups.values():
        first = group[0]
        row = {k: v for k, v in first.items() if k not in ("repeat", "frame_ms")}
        for k, v in first.items():
            if isinstance(v, float) and k not in ("ms_frame",):
                row[k] = statistics.median(g[k] for g in group)
        iv = median_interval([ms for g in group for ms in g["frame_ms"]])
        row.update(
            ms_frame=iv.median, ms_frame_lo=iv.lo, ms_frame_hi=iv.hi, noisy=iv.noisy, repeats=len(group), samples=iv.n
        )
        if row.get("raw_ray_ms", 0) and row["raw_ray_ms"] > 0:
            row["total_over_raw"] = row["ms_frame"] / row["raw_ray_ms"]
        out.append(row)
    return out
