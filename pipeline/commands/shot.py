"""`visreuse scenes shot ASSET --out shot.usda`: an asset put into a lit, framed shot."""

from __future__ import annotations

import sys

from core.ir import SceneError


def register_shot(sub) -> None:
    p = sub.add_parser(
        "shot",
        help="a new stage referencing ASSET with a framing camera and lights",
        description="Write a new stage that references ASSET, frames its bounds with "
        "a camera, lights it with a rig of the chosen kinds and names "
        "both in a UsdRender.Settings prim.",
    )
    p.add_argument("asset", metavar="ASSET", help="a USD file (.usd, .usda, .usdc, .usdz)")
    p.add_argument("--out", required=True, help="the shot stage to write (.usda)")
    p.add_argument(
        "--lights", default="rect", help="comma-separated light kinds: rect, distant, sphere, disk (default rect)"
    )
    p.add_argument("--resolution", default="640x360", help="WxH (default 640x360)")
    p.set_defaults(handler=_shot)


def _shot(args) -> int:
    from core.params import ParameterError

    from ..usd.shot import make_shot
    from .render import parse_resolution

    try:
        resolution = parse_resolution(args.resolution)
        sized = {} if resolution is None else {"resolution": resolution}  # absent: make_shot's default
        out = make_shot(args.asset, args.out, tuple(k.strip() for k in args.lights.split(",") if k.strip()), **sized)
    except (SceneError, ParameterError) as e:
        print(f"visreuse scenes shot: {e}", file=sys.stderr)
        return 1
    print(out)
    return 0
