"""USD stage -> validated scene IR (core.ir.Scene).

    scene = load_scene("scenes/usd/cornell.usda")

As a Hydra render delegate does, the loader renders what it can and records what it does not
honour exactly (Scene.approximations, one entry per kind); `strict=True` refuses each instead.
Broken data (NaN points, indices out of range, a material cycle) is a SceneError naming the
prim and attribute. What is skipped on purpose (USD semantics, not loss): invisible prims,
guide/proxy purpose prims, the inside of a material (shaders are read through the binding),
skeletons (their meshes are skinned), GeomSubsets (their mesh splits by them).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from pxr import Usd, UsdGeom, UsdLux, UsdRender, UsdShade, UsdSkel

from core.ir import Scene, SceneError, UnsupportedFeature, VplRequest

from ..view_coverage import GRID, MIN_SHARE, surface_share
from .camera import SHOT_HINT, load_camera, render_product, render_settings
from .implicit_gprims import is_implicit, load_implicit
from .lights import IGNORED as IGNORED_LIGHTS
from .lights import LIGHT_FILTERS_IGNORED, cylinder_light_meshes, is_light, link_meshes, load_light
from .lights import SUPPORTED as SUPPORTED_LIGHTS
from .mesh import load_mesh
from .point_instancer import instanced_lights, instanced_output, load_point_instancer
from .skinning import skinned_meshes
from .stage import StageContext, open_stage, usd_diagnostics

DEFAULT_RESOLUTION = (640, 360)
_ORGANISATIONAL = ("Xform", "Scope", "SkelRoot", "")  # "" is an untyped `def` or `over`
_SKIP_SUBTREE = (
    UsdShade.Material,
    UsdShade.NodeGraph,
    UsdShade.Shader,
    UsdRender.Settings,
    UsdRender.Product,
    UsdRender.Var,
    UsdSkel.Skeleton,
    UsdSkel.Animation,
    UsdSkel.BlendShape,
    UsdGeom.Subset,
)


def load_scene(
    path: str | Path, camera: str | None = None, resolution: tuple[int, int] | None = None, strict: bool = False
) -> Scene:
    """strict: refuse (SceneError) what would otherwise be approximated and recorded in
    Scene.approximations."""
    path = str(path)
    with usd_diagnostics() as diagnostics:
        stage = open_stage(path)
        ctx = StageContext.create(stage, path, strict=strict)
        declared = _declared(stage, path)
        meshes, lights, cameras = _traverse(ctx)
        lights += instanced_lights(ctx)
        vpl = _vpl(declared, path)
        link_meshes(ctx, lights, meshes + instanced_output(ctx)[0], vpl is not None)
        res, _ = _resolution(stage, path, resolution)
        cam = load_camera(ctx, cameras, camera, res)
        for m in meshes:
            if m.points_per_frame is not None and len(ctx.times) > 1:
                ctx.approximate(
                    "deforming motion vectors",
                    m.path.split("#")[0],
                    "temporal reprojection follows the mesh's transform, not its deformation "
                    "(the depth and normal tests reject the stale history it can reach)",
                    "points",
                )
        if not lights and not any(np.any(m.emission > 0) for m in meshes):
            raise SceneError(path, None, f"the stage has no light and no emissive mesh: {SHOT_HINT}")
    diagnostics.record(ctx)
    scene = Scene(
        path,
        res,
        len(ctx.times),
        ctx.fps,
        cam,
        meshes,
        lights,
        vpl,
        declared,
        textures=ctx.textures,
        approximations=list(ctx.approximations.values()),
        prototypes=instanced_output(ctx)[0],
        instances=instanced_output(ctx)[1],
    )
    _note_empty_view(scene)
    return scene


def _note_empty_view(scene: Scene) -> None:
    """A note (not an approximation: --strict does not refuse it) when the camera sees almost
    no surface: a batch would render black frames."""
    share = surface_share(scene)
    if share < MIN_SHARE:
        scene.approximations.append(
            {
                "kind": "camera sees no geometry",
                "prims": [scene.camera.path],
                "count": 1,
                "note": True,
                "what": f"{share:.1%} of a {GRID[0]}x{GRID[1]} grid of primary rays hit a surface at the first "
                "frame: check where the camera looks and the stage's metersPerUnit",
            }
        )


def _traverse(ctx: StageContext):
    meshes: list = []
    lights: list = []
    cameras: list = []
    skinned = skinned_meshes(ctx)
    it = iter(Usd.PrimRange(ctx.stage.GetPseudoRoot(), Usd.TraverseInstanceProxies()))
    for prim in it:
        if prim.IsPseudoRoot():
            continue
        if any(prim.IsA(t) for t in _SKIP_SUBTREE) or not _rendered(ctx, prim):
            it.PruneChildren()
            continue
        try:
            if prim.IsA(UsdGeom.Camera):
                cameras.append(prim)
            elif prim.IsA(UsdGeom.PointInstancer):
                it.PruneChildren()  # prototypes render through their instances only
                meshes += load_point_instancer(ctx, prim, _subtree_meshes, load_lights=_subtree_lights)
            elif is_light(prim) or prim.IsA(UsdLux.LightFilter):
                _light(ctx, prim, lights, meshes)
            else:
                meshes += _geometry(ctx, prim, skinned)
        except UnsupportedFeature as e:
            ctx.approximate(
                f"unsupported: {e.attribute or prim.GetTypeName()}",
                str(prim.GetPath()),
                f"{e.args[0].split(': ', 1)[-1]}; left out",
                e.attribute,
            )
        except SceneError:
            raise
        except Exception as e:  # a value of a shape no reader expected: one line naming the prim
            raise SceneError(str(prim.GetPath()), None, f"cannot be read: {type(e).__name__}: {e}") from e
    return meshes, lights, cameras


def _geometry(ctx: StageContext, prim, skinned) -> list:
    path, kind = str(prim.GetPath()), str(prim.GetTypeName())
    if prim.IsA(UsdGeom.Mesh):
        if path in skinned:
            return load_mesh(ctx, prim, *skinned[path])
        return load_mesh(ctx, prim)
    if is_implicit(prim):
        return load_implicit(ctx, prim)
    if prim.IsA(UsdGeom.Gprim):
        raise UnsupportedFeature(path, None, f"{kind} geometry (curves, points, NURBS) is not rendered")
    if kind not in _ORGANISATIONAL and not prim.IsA(UsdGeom.Xform):
        ctx.approximate(
            "unknown prim type",
            path,
            "prims of types visreuse does not know are skipped (their children are still traversed)",
        )
    return []


def _light(ctx: StageContext, prim, lights: list, meshes: list) -> None:
    path, kind = str(prim.GetPath()), str(prim.GetTypeName())
    if prim.IsA(UsdLux.LightFilter):
        ctx.approximate("light filter", path, LIGHT_FILTERS_IGNORED)
        return
    if prim.IsA(UsdGeom.Mesh) or prim.HasAPI(UsdLux.MeshLightAPI):
        ctx.approximate(
            "mesh light",
            path,
            "MeshLightAPI: the mesh is rendered but does not emit (use an emissiveColor material)",
            "MeshLightAPI",
        )
        if prim.IsA(UsdGeom.Mesh):
            meshes += load_mesh(ctx, prim)
        return
    if prim.IsA(UsdLux.CylinderLight):
        meshes += cylinder_light_meshes(ctx, prim)
        return
    if kind not in SUPPORTED_LIGHTS and kind not in IGNORED_LIGHTS:
        raise UnsupportedFeature(path, kind, f"light type {kind or 'LightAPI'!r} is not supported")
    light = load_light(ctx, prim)
    if light is not None:  # None: ignored and recorded (e.g. a PortalLight)
        lights.append(light)


def _subtree_meshes(ctx: StageContext, root) -> list:
    """The meshes of a PointInstancer prototype, with their world transforms."""
    out = []
    it = iter(Usd.PrimRange(root, Usd.TraverseInstanceProxies()))
    for prim in it:
        if any(prim.IsA(t) for t in _SKIP_SUBTREE) or not _rendered(ctx, prim):
            it.PruneChildren()
        elif prim.IsA(UsdGeom.PointInstancer):
            it.PruneChildren()  # nested: copied (the outer instancer instances these copies)
            out += load_point_instancer(ctx, prim, _subtree_meshes, instance=False, load_lights=_subtree_lights)
        elif not (is_light(prim) or prim.IsA(UsdGeom.Camera)):
            try:
                out += _geometry(ctx, prim, {})
            except UnsupportedFeature as e:
                ctx.approximate(
                    f"unsupported: {e.attribute or prim.GetTypeName()}",
                    str(prim.GetPath()),
                    f"{e.args[0].split(': ', 1)[-1]}; left out",
                )
    return out


def _subtree_lights(ctx: StageContext, root) -> list:
    """The lights of a PointInstancer prototype (their instances become the scene's lights)."""
    out: list = []
    it = iter(Usd.PrimRange(root, Usd.TraverseInstanceProxies()))
    for prim in it:
        if any(prim.IsA(t) for t in _SKIP_SUBTREE) or not _rendered(ctx, prim) or prim.IsA(UsdGeom.PointInstancer):
            it.PruneChildren()
        elif is_light(prim) and not prim.IsA(UsdLux.CylinderLight):
            light = load_light(ctx, prim) if str(prim.GetTypeName()) in SUPPORTED_LIGHTS else None
            if light is not None and light.type != "dome":
                out.append(light)
    return out


def scene_resolution(path: str | Path) -> tuple[int, int]:
    """The scene's own (width, height), without loading its geometry."""
    return _resolution(open_stage(path), str(path), None)[0]


def resolution_source(path: str | Path) -> str:
    """Where a scene's resolution comes from: the Settings prim's path, or "default"."""
    return _resolution(open_stage(path), str(path), None)[1]


def _rendered(ctx: StageContext, prim) -> bool:
    """USD's own visibility and purpose rules; animated visibility cannot be honoured."""
    if not prim.IsA(UsdGeom.Imageable):
        return True
    img = UsdGeom.Imageable(prim)
    if img.GetPurposeAttr().HasAuthoredValue() and img.GetPurposeAttr().Get() in (
        UsdGeom.Tokens.guide,
        UsdGeom.Tokens.proxy,
    ):
        return False
    vis = img.GetVisibilityAttr()
    if vis.ValueMightBeTimeVarying():
        raise SceneError(str(prim.GetPath()), "visibility", "animated visibility is not supported")
    return vis.Get(ctx.t0) != UsdGeom.Tokens.invisible


def _resolution(stage, path: str, override) -> tuple[tuple[int, int], str]:
    if override is not None:
        w, h = (int(v) for v in override)
        if w < 1 or h < 1:
            raise SceneError(path, "resolution", f"{override} must be positive")
        return (w, h), "argument"
    settings = render_settings(stage)
    if not settings:
        return DEFAULT_RESOLUTION, "default"
    product = render_product(stage)
    source = product if product and product.GetResolutionAttr().HasAuthoredValue() else settings
    value = source.GetResolutionAttr().Get()
    where = str(source.GetPath())
    if value is None or value[0] < 1 or value[1] < 1:
        raise SceneError(where, "resolution", f"{value} must be two positive integers")
    return (int(value[0]), int(value[1])), where


def _plain(value: Any) -> Any:
    """customLayerData (Vt arrays, Gf vectors, nested dicts) -> JSON-ready Python values."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (str, bool, int, float)) or value is None:
        return value
    try:
        return [_plain(v) for v in value]
    except TypeError:
        return str(value)


def _declared(stage, path: str) -> dict:
    data = stage.GetRootLayer().customLayerData.get("visreuse", {})
    if not isinstance(data, dict):
        raise SceneError(path, "customLayerData.visreuse", f"must be a dictionary, not {type(data).__name__}")
    return _plain(data)


def _vpl(declared: dict, path: str) -> VplRequest | None:
    where = "customLayerData.visreuse.vpl"
    request = declared.get("vpl")
    if request is None or request is False:
        return None
    if request is True:
        return VplRequest()
    if not isinstance(request, dict) or set(request) - {"count", "clamp"}:
        raise SceneError(path, where, f"{request!r}: expected true or {{count: N, clamp: c}}")
    count, clamp = request.get("count", VplRequest.count), request.get("clamp", VplRequest.clamp)
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise SceneError(path, where, f"count {count!r} must be an integer >= 1")
    if isinstance(clamp, bool) or not isinstance(clamp, (int, float)) or not np.isfinite(clamp) or clamp <= 0:
        raise SceneError(path, where, f"clamp {clamp!r} must be a number > 0")
    return VplRequest(int(count), float(clamp))
