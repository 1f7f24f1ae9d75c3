"""The batch specs of `visreuse sweep SCENE`: the cost/accuracy grid of one scene, built as
TOML text and parsed by spec.loads, so it is validated and run like any other spec.

One axis at a time around RTXDI's defaults (named [sweeps.*], not one cartesian product: the
product of these axes is ~100 settings a method, too many for 2 cores):
- ray budget, for the visibility-reuse methods (wyman2021, tokuyoshi2024 and variants):
  rays=fraction with spatial_fraction 0 / 0.25 / 0.5 / 1 (about 1 / 1.25 / 1.5 / 2 rays per
  shaded pixel) and rays=spatial with spatial_k 2 / 3 (about 3 / 4). Measured rays/pixel is
  lower wherever a neighbour is rejected (outside the image, normal/depth test) or a pixel sees
  background, and RTXDI's 32 px radius rejects many on a small image: on petit_coin the
  default schedule measures ~1.05 rays/pixel at 96x54, 1.55 at 640x360, 1.75 at 1280x720, so
  the reported rays axis is the measured one, not the schedule's nominal budget;
- spatial_k 2 / 3 for restir and bitterli2020 as well: their ray count is fixed (restir 1 final
  ray, bitterli2020 initial + final), so for them this axis moves time and error only;
- m_init 4 / 16 / 32 (default 8) for every method: candidates cost time, not rays.
The second, larger resolution runs the defaults and the ray-budget axis only: it shows how
cost grows with pixels without doubling the whole grid. Each resolution is its own Spec (a
spec has one resolution), hence its own run in the store.
"""

from __future__ import annotations

from dataclasses import dataclass

from core.method_table import methods

from .spec import Spec, loads

# The ray-budget axis applies where shading reuses a carried visibility (the table's `combine`).
VISIBILITY_REUSE = [m.id for m in methods().values() if m.combine != "none" and not m.reference]


@dataclass(frozen=True)
class SweepSize:
    resolutions: tuple[tuple[int, int], tuple[int, int]]
    frames: int
    fractions: tuple[float, ...]
    spatial_k: tuple[int, ...]
    m_init: tuple[int, ...]
    reference_spp: int


FULL = SweepSize(((96, 54), (192, 108)), 6, (0.0, 0.25, 0.5, 1.0), (2, 3), (4, 16, 32), 512)
QUICK = SweepSize(((32, 18), (48, 27)), 3, (0.0, 0.5), (2,), (16,), 64)


def _toml_list(values) -> str:
    return "[" + ", ".join(repr(v) if not isinstance(v, str) else f'"{v}"' for v in values) + "]"


def sweep_toml(
    scene: str,
    backend: str,
    resolution: tuple[int, int],
    size: SweepSize,
    *,
    seeds: int,
    frames: int | None,
    full_grid: bool,
    methods: list[str] | None = None,
) -> str:
    lines = [
        f'name = "sweep {scene} {resolution[0]}x{resolution[1]}"',
        f"scenes = {_toml_list([scene])}",
        f"backends = {_toml_list([backend])}",
        f"methods = {_toml_list(methods)}" if methods else 'methods = "plan"',
        f"seeds = {_toml_list(list(range(seeds)))}",
        f"frames = {frames or size.frames}",
        f"resolution = {_toml_list(list(resolution))}",
        "[reference]",
        f"spp = {size.reference_spp}",
        "[sweeps.rays_fraction]",
        f"methods = {_toml_list(VISIBILITY_REUSE)}",
        'rays = ["fraction"]',
        f"spatial_fraction = {_toml_list(list(size.fractions))}",
    ]
    if full_grid:
        lines += [
            "[sweeps.spatial_k]",
            f"spatial_k = {_toml_list(list(size.spatial_k))}",
            "[sweeps.m_init]",
            f"m_init = {_toml_list(list(size.m_init))}",
        ]
    return "\n".join(lines) + "\n"


def sweep_specs(
    scene: str,
    backend: str = "embree",
    *,
    seeds: int = 1,
    frames: int | None = None,
    resolution: tuple[int, int] | None = None,
    quick: bool = False,
    methods: list[str] | None = None,
) -> list[Spec]:
    """[main grid spec, larger-resolution spec]. `resolution` replaces the main size; the
    second size is then twice it in each dimension. `methods` (default: the scene's effect
    plan) restricts which methods run."""
    size = QUICK if quick else FULL
    main = (resolution[0], resolution[1]) if resolution else size.resolutions[0]
    big = (2 * main[0], 2 * main[1]) if resolution else size.resolutions[1]
    return [
        loads(
            sweep_toml(scene, backend, res, size, seeds=seeds, frames=frames, full_grid=full, methods=methods),
            f"<sweep {scene} {res[0]}x{res[1]}>",
        )
        for res, full in ((main, True), (big, False))
    ]
