"""USD stage -> validated scene IR (pipeline.ir.Scene).

    scene = load_scene("scenes/usd/cornell.usda")

Anything the IR cannot honour raises SceneError(prim, attribute, message); nothing is skipped
silently. What is skipped on purpose (USD semantics, not loss): invisible prims, guide/proxy
purpose prims, the inside of a material (shaders are read through the binding).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from pxr import Usd, UsdGeom, UsdLux, UsdRender, UsdShade

from .ir import Camera, Scene, SceneError, VplRequest
from .usd_lights import is_light, load_light
from .usd_mesh import load_mesh
from .usd_stage import StageContext, open_stage

DEFAULT_RESOLUTION = (640, 360)
_ORGANISATIONAL = ("Xform", "Scope", "")          # "" is an untyped `def` or `over`
_SKIP_SUBTREE = (UsdShade.Material, UsdShade.NodeGraph, UsdShade.Shader,
                 UsdRender.Settings, UsdRender.Product, UsdRender.Var)


def load_scene(path: str | Path, camera: str | None = None,
               resolution: tuple[int, int] | None = None, strict: bool = False) -> Scene:
    """strict: refuse (SceneError) what would otherwise be approximated and recorded in
    Scene.approximations."""
    path = str(path)
    stage = open_stage(path)
    ctx = StageContext.create(stage, path, strict=strict)
    declared = _declared(stage, path)
    meshes, lights, cameras = [], [], []
    it = iter(Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies()))
    for prim in it:
        if prim.IsPseudoRoot():
            continue
        if any(prim.IsA(t) for t in _SKIP_SUBTREE):
            it.PruneChildren()
            continue
        if not _rendered(ctx, prim):
            it.PruneChildren()
            continue
        if prim.IsA(UsdGeom.Camera):
            cameras.append(prim)
        elif prim.IsA(UsdLux.LightFilter):
            raise SceneError(str(prim.GetPath()), None,
                             f"light filters ({prim.GetTypeName()}) are not supported")
        elif is_light(prim):
            if prim.IsA(UsdGeom.Mesh) or prim.HasAPI(UsdLux.MeshLightAPI):
                raise SceneError(str(prim.GetPath()), None, "mesh lights (MeshLightAPI) are not "
                                 "supported; use an emissiveColor material instead")
            lights.append(load_light(ctx, prim))
        elif prim.IsA(UsdGeom.Mesh):
            meshes.append(load_mesh(ctx, prim))
        elif prim.IsA(UsdGeom.Subset):
            raise SceneError(str(prim.GetPath()), "familyName",
                             "GeomSubsets (per-face materials) are not supported")
        elif prim.IsA(UsdGeom.Gprim):
            raise SceneError(str(prim.GetPath()), None,
                             f"unsupported prim type {prim.GetTypeName()!r}: only Mesh geometry "
                             "is supported (convert it to a mesh)")
        elif str(prim.GetTypeName()) not in _ORGANISATIONAL:
            raise SceneError(str(prim.GetPath()), None,
                             f"unsupported prim type {prim.GetTypeName()!r}")
    res, _ = _resolution(stage, path, resolution)
    scene = Scene(path, res, len(ctx.times), ctx.fps, _camera(ctx, cameras, camera),
                  meshes, lights, _vpl(declared, path), declared,
                  approximations=list(ctx.approximations.values()))
    return scene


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
            UsdGeom.Tokens.guide, UsdGeom.Tokens.proxy):
        return False
    vis = img.GetVisibilityAttr()
    if vis.ValueMightBeTimeVarying():
        raise SceneError(str(prim.GetPath()), "visibility", "animated visibility is not supported")
    return vis.Get(ctx.t0) != UsdGeom.Tokens.invisible


def _camera(ctx: StageContext, cameras: list, wanted: str | None) -> Camera:
    if wanted is not None:
        prim = ctx.stage.GetPrimAtPath(wanted)
        if not prim or not prim.IsA(UsdGeom.Camera):
            found = ", ".join(str(c.GetPath()) for c in cameras) or "none"
            raise SceneError(wanted, None, f"no UsdGeom.Camera at this path (cameras: {found})")
    elif cameras:
        prim = cameras[0]
    else:
        raise SceneError(ctx.path, None, "the stage has no UsdGeom.Camera")
    path = str(prim.GetPath())
    cam = UsdGeom.Camera(prim)
    projection = ctx.value(prim, cam.GetProjectionAttr())
    if projection != UsdGeom.Tokens.perspective:
        raise SceneError(path, "projection", f"{projection!r}: only perspective is supported")
    focal = float(ctx.value(prim, cam.GetFocalLengthAttr()))
    vaperture = float(ctx.value(prim, cam.GetVerticalApertureAttr()))
    if not (np.isfinite(focal) and focal > 0):
        raise SceneError(path, "focalLength", f"{focal} must be > 0")
    if not (np.isfinite(vaperture) and vaperture > 0):
        raise SceneError(path, "verticalAperture", f"{vaperture} must be > 0")
    near, far = (float(x) * ctx.meters_per_unit for x in ctx.value(prim, cam.GetClippingRangeAttr()))
    if not (np.isfinite(near) and np.isfinite(far) and 0 < near < far):
        raise SceneError(path, "clippingRange", f"({near}, {far}) m must satisfy 0 < near < far")
    return Camera(path, ctx.to_world(prim), (vaperture / 2.0) / focal, near, far)


def _resolution(stage, path: str, override) -> tuple[tuple[int, int], str]:
    if override is not None:
        w, h = (int(v) for v in override)
        if w < 1 or h < 1:
            raise SceneError(path, "resolution", f"{override} must be positive")
        return (w, h), "argument"
    settings = None
    wanted = stage.GetMetadata("renderSettingsPrimPath")
    if wanted:
        settings = UsdRender.Settings(stage.GetPrimAtPath(wanted))
    if not settings:
        settings = next((UsdRender.Settings(p) for p in stage.Traverse()
                         if p.IsA(UsdRender.Settings)), None)
    if not settings:
        return DEFAULT_RESOLUTION, "default"
    value = settings.GetResolutionAttr().Get()
    where = str(settings.GetPath())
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
