"""`visreuse scenes shot ASSET --out shot.usda`: an asset put into a lit, framed shot."""

from __future__ import annotations

import sys

from core.ir import SceneError


def register_shot(sub) -> None:
    p = sub.add_parser(
        "shot",
        help="a new stage over ASSET with a framing camera (and lights where it has none)",
        description="Write a new stage that takes the whole of ASSET as its sublayer (every root "
        "prim, its sublayers and its own lights), frames its bounds with a camera and names it in "
        "a UsdRender.Settings prim. An asset without lights gets a rig of the chosen kinds; "
        "--replace-lights swaps the asset's own lights for the rig.",
    )
    p.add_argument("asset", metavar="ASSET", help="a USD file (.usd, .usda, .usdc, .usdz)")
    p.add_argument("--out", required=True, help="the shot stage to write (.usda)")
    p.add_argument(
        "--lights", default="rect", help="comma-separated light kinds: rect, distant, sphere, disk (default rect)"
    )
    p.add_argument("--resolution", default="640x360", help="WxH (default 640x360)")
    p.add_argument(
        "--replace-lights", action="store_true", help="deactivate the asset's own lights and light it with the rig"
    )
    p.set_defaults(handler=_shot)


def _shot(args) -> int:
    from core.params import ParameterError

    from ..usd.shot import make_shot
    from .render import parse_resolution

    try:
        resolution = parse_resolution(args.resolution)
        sized = {} if resolution is None else {"resolution": resolution}  # absent: make_shot's default
        kinds = tuple(k.strip() for k in args.lights.split(",") if k.strip())
        shot = make_shot(args.asset, args.out, kinds, replace_lights=args.replace_lights, **sized)
    except (SceneError, ParameterError) as e:
        print(f"visreuse scenes shot: {e}", file=sys.stderr)
        return 1
    except Exception as e:  # a bug of ours (or a library's refusal we did not foresee): one line
        said = " ".join(str(e).split())  # a pxr.Tf.ErrorException spans lines
        print(f"visreuse scenes shot: {args.asset}: internal error: {type(e).__name__}: {said}", file=sys.stderr)
        return 2
    print(shot.out)
    print(f"  kept the whole asset: {len(shot.roots)} root prim(s) ({', '.join(shot.roots[:6])})")
    if shot.asset_lights:
        verb = "deactivated" if shot.replaced else "kept"
        print(f"  {verb} the asset's {len(shot.asset_lights)} light(s): {', '.join(shot.asset_lights[:6])}")
    if shot.rig:
        print(f"  added the light rig: {', '.join(shot.rig)}")
    return 0
