"""The scaling suites: what grows in each (lights, triangles, triangles beside a moving mesh,
pixels, backend) and the sizes.
`run_suites` yields result rows as they are measured, each tagged with its suite and x value."""
from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path
from collections.abc import Iterator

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
    scene_resolution: tuple[int, int]     # for the lights and triangles suites
    backend_resolution: tuple[int, int]   # small: lavapipe renders on the CPU
    frames: int


FULL = Sizes((10, 100, 1000, 10000, 100000), (1000, 10000, 100000, 1000000),
             ((160, 90), (320, 180), (640, 360), (1280, 720)), (320, 180), (96, 54), 6)
QUICK = Sizes((10, 100), (1000,), ((24, 16), (48, 27)), (32, 18), (24, 16), 3)


def available_backends() -> list[str]:
    return [n for n, r in renderers().items() if r.availability()[0]]


def run_suites(sizes: Sizes, backends: list[str], work: Path | None = None) -> Iterator[dict]:
    from pipeline.scenes_index import resolve
    with tempfile.TemporaryDirectory(dir=work) as tmp_name:
        tmp = Path(tmp_name)
        for n in sizes.lights:
            yield {"suite": "lights", "x": n, "scene": f"lights_{n}",
                   **measure(light_scene(tmp, n, sizes.scene_resolution), "embree", METHOD,
                             sizes.scene_resolution, sizes.frames, tmp / f"l{n}")}
        for n in sizes.triangles:
            yield {"suite": "triangles", "x": n, "scene": f"triangles_{n}",
                   **measure(triangle_scene(tmp, n, sizes.scene_resolution), "embree", METHOD,
                             sizes.scene_resolution, sizes.frames, tmp / f"t{n}")}
        for n in sizes.triangles:
            # A moving box beside n static triangles: what each frame pays to follow it.
            yield {"suite": "moving", "x": n, "scene": f"moving_{n}",
                   **measure(triangle_scene(tmp, n, sizes.scene_resolution, moving=True), "embree", METHOD,
                             sizes.scene_resolution, sizes.frames, tmp / f"m{n}")}
        shadow = resolve(SHADOW_SCENE)
        for w, h in sizes.resolutions:
            yield {"suite": "resolution", "x": w * h, "scene": SHADOW_SCENE,
                   **measure(shadow, "embree", METHOD, (w, h), sizes.frames, tmp / f"r{w}")}
        for b in backends:
            yield {"suite": "backends", "x": sizes.backend_resolution[0] * sizes.backend_resolution[1], "scene": SHADOW_SCENE,
                   **measure(shadow, b, METHOD, sizes.backend_resolution, sizes.frames, tmp / f"b{b}")}
