"""`visreuse scenes list | check SCENE...`: the bundled scenes, and validating any scene."""

from __future__ import annotations

import json
import sys

from core.ir import SceneError


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "scenes",
        help="list the bundled scenes or check scenes",
        description="List the bundled scenes, or check scenes: load, "
        "validate, plan and round-trip through the interchange.",
    )
    sub = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    lst = sub.add_parser("list", help="the bundled scenes with purpose, frames, lights, resolution")
    lst.set_defaults(handler=_list)
    chk = sub.add_parser("check", help="load + validate + interchange round-trip; exit 1 on failure")
    chk.add_argument("scenes", nargs="+", metavar="SCENE", help="a bundled scene id or a USD file")
    chk.add_argument(
        "--strict", action="store_true", help="refuse any feature that would be approximated (listed otherwise)"
    )
    chk.add_argument("--json", action="store_true", help="print one JSON object per scene as a list")
    chk.set_defaults(handler=_check)
    from .shot import register_shot

    register_shot(sub)


def _list(args) -> int:
    from ..scenes_index import bundled
    from ..usd.loader import load_scene, resolution_source

    status = 0
    print(f"{'scene':16s} {'frames':>6s} {'lights':>6s} {'emissive':>8s} {'resolution':>10s}  purpose")
    for path in bundled():
        try:
            scene = load_scene(path)
        except SceneError as e:
            print(f"{path.stem:16s} error: {e}")
            status = 1
            continue
        w, h = scene.resolution
        res = f"{w}x{h}" + ("*" if resolution_source(path) == "default" else "")
        print(
            f"{path.stem:16s} {scene.frames:6d} {len(scene.lights):6d} "
            f"{len(scene.emissive_meshes):8d} {res:>10s}  {scene.declared.get('purpose', '')}"
        )
    return status


def _backend_instancing() -> dict[str, str]:
    """Each installed backend's Renderer.instancing ("instanced" or "copies")."""
    from renderers.registry import load_all

    return {name: r.instancing for name, r in load_all().items() if not isinstance(r, Exception)}


def _check(args) -> int:
    from core.instances import instancing_summary

    from ..approximations import format_all
    from ..scene_check import check_scene
    from ..scenes_index import resolve

    status = 0
    rows = []
    for name in args.scenes:
        try:
            scene = check_scene(resolve(name), strict=args.strict)
        except (SceneError, FileNotFoundError) as e:
            rows.append({"scene": name, "ok": False, "error": str(e)})
            args.json or print(f"FAIL {name}: {e}")
            status = 1
            continue
        except Exception as e:  # a bug of ours, still one line: the other scenes are checked
            rows.append({"scene": name, "ok": False, "error": f"internal error: {type(e).__name__}: {e}"})
            args.json or print(f"FAIL {name}: internal error: {type(e).__name__}: {e}")
            status = 2
            continue
        rows.append(
            {
                "scene": name,
                "ok": True,
                "frames": scene.frames,
                "meshes": len(scene.meshes),
                "lights": len(scene.lights),
                "resolution": list(scene.resolution),
                "approximations": scene.approximations,
                "instances": scene.instance_count,
                "prototypes": len(scene.prototypes),
                "instancing": _backend_instancing() if scene.instances else {},
            }
        )
        if not args.json:
            print(
                f"ok   {name}: {scene.frames} frame(s), {len(scene.meshes)} mesh(es), "
                f"{len(scene.lights)} light(s), {scene.resolution[0]}x{scene.resolution[1]}"
            )
            for line in format_all(scene.approximations):
                print(f"     {line}")
            if scene.instances:
                print(f"     {instancing_summary(scene, _backend_instancing())}")
    if args.json:
        print(json.dumps(rows, indent=1))
    sys.stdout.flush()
    return status
