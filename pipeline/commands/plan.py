"""`visreuse plan SCENE [--json]`: the effect plan of a scene."""

from __future__ import annotations

import json
import sys

from core.ir import SceneError


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "plan",
        help="print a scene's effect plan",
        description="Which passes, methods and metrics a scene calls for, and why the others are skipped.",
    )
    p.add_argument("scene", metavar="SCENE", help="a bundled scene id or a USD file")
    p.add_argument("--json", action="store_true", help="print the plan as JSON")
    p.set_defaults(handler=_plan)


def _plan(args) -> int:
    from ..plan import make_plan
    from ..scenes_index import resolve
    from ..usd.loader import load_scene

    try:
        plan = make_plan(load_scene(resolve(args.scene)))
    except (SceneError, FileNotFoundError) as e:
        print(f"visreuse plan: {e}", file=sys.stderr)
        return 2
    print(json.dumps(plan.to_dict(), indent=1) if args.json else plan.format())
    return 0
