"""`visreuse render SCENE --backend B --method M --out DIR`: one job, as the batch runs it."""

from __future__ import annotations

import sys
from collections.abc import Callable

from core.interchange import InterchangeError
from core.ir import SceneError
from core.params import ParameterError, parse_sets, validate_method
from pipeline.job_scene import attach_interchange
from renderers.base import Job, RenderError, RenderResult
from renderers.registry import get

from ..scenes_index import resolve


def parse_resolution(text: str | None) -> tuple[int, int] | None:
    if text is None:
        return None
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise ParameterError(f"--resolution {text!r}: expected WxH, e.g. 640x360") from None
    if w < 1 or h < 1 or w > 16384 or h > 16384:
        raise ParameterError(f"--resolution {text!r}: each side must be in 1..16384")
    return (w, h)


def run(args) -> int:
    try:
        scene = resolve(args.scene)
        validate_method(args.method)
        params = parse_sets(args.set)
        if args.spp < 1:
            raise ParameterError(f"--spp {args.spp}: must be >= 1")
        if args.frames is not None and args.frames < 1:
            raise ParameterError(f"--frames {args.frames}: must be >= 1")
        if args.seed < 0:
            raise ParameterError(f"--seed {args.seed}: must be >= 0")
        renderer = get(args.backend)
        if args.strict:  # the backend loads the scene again; refuse before it renders
            from ..usd.loader import load_scene

            load_scene(scene, resolution=parse_resolution(args.resolution), strict=True)
        job = attach_interchange(
            Job(
                scene=str(scene),
                backend=args.backend,
                method=args.method,
                out=args.out,
                params=params,
                seed=args.seed,
                frames=args.frames,
                spp=args.spp,
                resolution=parse_resolution(args.resolution),
            )
        )
        if args.raw_ray_baseline and not getattr(renderer, "supports_raw_ray_baseline", False):
            raise ParameterError(f"--raw-ray-baseline: the {args.backend} backend cannot time bare rays")
    except (ParameterError, SceneError, InterchangeError, KeyError, FileNotFoundError) as e:
        msg = e.args[0] if isinstance(e, KeyError) and e.args else e
        print(f"visreuse render: {msg}", file=sys.stderr)
        return 2  # bad input (an unknown scene, backend, method or value): nothing rendered
    try:
        if args.raw_ray_baseline:
            # supports_raw_ray_baseline (checked above): this backend's render takes raw_ray_baseline
            render_bare: Callable[..., RenderResult] = renderer.render
            result = render_bare(job, raw_ray_baseline=True)
        else:
            result = renderer.render(job)
    except (SceneError, InterchangeError) as e:  # found while loading the scene
        print(f"visreuse render: {e}", file=sys.stderr)
        return 2
    except RenderError as e:
        print(f"visreuse render: {e}", file=sys.stderr)
        return 1
    rpp = [t["rays_per_pixel"] for t in result.record["timings"]]
    ms = [t["ms"]["total"] for t in result.record["timings"]]
    median_ms = sorted(ms)[len(ms) // 2]
    raw = sorted(t["raw_ray_ms"] for t in result.record["timings"] if "raw_ray_ms" in t)
    raw_note = ""
    if raw:
        median_raw = raw[len(raw) // 2]
        ratio = f", {median_ms / median_raw:.1f}x" if median_raw > 0 else ""
        raw_note = f", the same rays bare {median_raw:.1f} ms{ratio}"
    print(
        f"{len(result.frames)} frame(s) -> {result.out}  "
        f"(median {median_ms:.1f} ms/frame, {sum(rpp) / len(rpp):.2f} rays/pixel{raw_note})"
    )
    return 0


def register(sub) -> None:
    p = sub.add_parser(
        "render",
        help="render one scene with one backend and method",
        description="Render one job; writes DIR/frame_NNNN.exr and DIR/render.json.",
    )
    p.add_argument("scene", help="a bundled scene id (see `visreuse scenes list`) or a .usda path")
    p.add_argument("--backend", default="embree", help="renderer plugin (see `visreuse backends`)")
    p.add_argument("--method", required=True, help="method id of docs/spec.md, e.g. tokuyoshi2024")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--frames", type=int, default=None, help="frames to render (default: the scene's range)")
    p.add_argument("--spp", type=int, default=256, help="samples per pixel of `reference` (default 256)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--resolution", default=None, help="WxH, overrides the scene's UsdRender.Settings")
    p.add_argument(
        "--strict", action="store_true", help="refuse a scene with any approximated feature instead of rendering it"
    )
    p.add_argument(
        "--raw-ray-baseline",
        action="store_true",
        help="also time each frame's shadow-ray count traced bare from the frame's G-buffer to "
        "light points (render.json timings: raw_ray_ms), to read the frame as a multiple of it",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="method parameter (m_init, m_cap, spatial_k, spatial_radius, mis, rays, "
        "spatial_fraction, max_age, max_distance, temporal, normal_threshold, "
        "depth_threshold, target)",
    )
    p.set_defaults(handler=run)
