"""`visreuse scenes shot`: put an asset (often unlit and without a camera) into a lit shot.

A new stage references the asset (its defaultPrim, else its first root prim), keeps its upAxis
and metersPerUnit (a reference does not convert them), frames its bounds (UsdGeom.BBoxCache)
with a camera looking at it from the front and above, adds a light rig of the chosen kinds
sized and placed from the bounds, and a UsdRender.Settings prim naming camera and resolution.
The lights' intensities give an irradiance of about pi at the asset's centre (a white surface
facing the light shows radiance about 1).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

from pxr import Gf, Usd, UsdGeom, UsdLux, UsdRender

from core.ir import SceneError

LIGHT_KINDS = ("rect", "distant", "sphere", "disk")
FOCAL_MM, VERTICAL_APERTURE_MM = 35.0, 20.25


def make_shot(
    asset: str | Path, out: str | Path, lights: tuple[str, ...] = ("rect",), resolution: tuple[int, int] = (640, 360)
) -> str:
    asset, out = Path(asset), Path(out)
    unknown = [k for k in lights if k not in LIGHT_KINDS]
    if unknown or not lights:
        raise SceneError(str(out), "lights", f"{','.join(lights)!r}: choose from {', '.join(LIGHT_KINDS)}")
    source = Usd.Stage.Open(str(asset)) if asset.is_file() else None
    if source is None:
        raise SceneError(str(asset), None, "no such file or not a USD stage")
    root = source.GetDefaultPrim() or next(iter(source.GetPseudoRoot().GetChildren()), None)
    if root is None:
        raise SceneError(str(asset), None, "the asset has no root prim to reference")
    out.parent.mkdir(parents=True, exist_ok=True)
    stage = Usd.Stage.CreateNew(str(out))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.GetStageUpAxis(source))
    UsdGeom.SetStageMetersPerUnit(stage, UsdGeom.GetStageMetersPerUnit(source))
    shot = UsdGeom.Xform.Define(stage, "/Shot")
    stage.SetDefaultPrim(shot.GetPrim())
    holder = stage.DefinePrim("/Shot/Asset")
    relative = os.path.relpath(asset.resolve(), out.resolve().parent)
    holder.GetReferences().AddReference(relative, root.GetPath())
    centre, radius = _bounds(stage, holder, asset)
    up = Gf.Vec3d(0, 0, 1) if UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z else Gf.Vec3d(0, 1, 0)
    front = Gf.Vec3d(0, -1, 0) if up[2] else Gf.Vec3d(0, 0, 1)
    aspect = resolution[0] / resolution[1]
    _camera(stage, centre, radius, up, front, aspect)
    for kind in lights:
        _light(stage, kind, centre, radius, up, front)
    settings = UsdRender.Settings.Define(stage, "/Render/Settings")
    settings.GetResolutionAttr().Set(Gf.Vec2i(*resolution))
    settings.GetCameraRel().SetTargets(["/Shot/Camera"])
    stage.SetMetadata("renderSettingsPrimPath", "/Render/Settings")
    stage.GetRootLayer().Save()
    return str(out)


def _bounds(stage, prim, asset) -> tuple[Gf.Vec3d, float]:
    cache = UsdGeom.BBoxCache(Usd.TimeCode.EarliestTime(), [UsdGeom.Tokens.default_, UsdGeom.Tokens.render])
    box = cache.ComputeWorldBound(prim).ComputeAlignedRange()
    if box.IsEmpty():
        raise SceneError(str(asset), None, "the asset has no geometry with bounds to frame")
    radius = 0.5 * (box.GetMax() - box.GetMin()).GetLength()
    return box.GetMidpoint(), max(radius, 1e-6)


def _look_at(prim, eye, centre, up) -> None:
    matrix = Gf.Matrix4d().SetLookAt(eye, centre, up).GetInverse()  # camera/light -> world
    UsdGeom.Xformable(prim).AddTransformOp().Set(matrix)


def _camera(stage, centre, radius, up, front, aspect) -> None:
    cam = UsdGeom.Camera.Define(stage, "/Shot/Camera")
    cam.GetFocalLengthAttr().Set(FOCAL_MM)
    cam.GetVerticalApertureAttr().Set(VERTICAL_APERTURE_MM)
    cam.GetHorizontalApertureAttr().Set(VERTICAL_APERTURE_MM * aspect)
    half = math.atan(0.5 * VERTICAL_APERTURE_MM * min(aspect, 1.0) / FOCAL_MM)
    distance = 1.1 * radius / math.sin(half)  # the bounding sphere fits the frame
    direction = (front + 0.35 * up).GetNormalized()
    cam.GetClippingRangeAttr().Set(Gf.Vec2f(max(distance - 2 * radius, 0.01 * distance), distance + 2 * radius))
    _look_at(cam.GetPrim(), centre + direction * distance, centre, up)


def _light(stage, kind: str, centre, radius, up, front) -> None:
    side = Gf.Cross(up, front)
    place = {
        "rect": front + up + 0.5 * side,
        "disk": front + up - 0.5 * side,
        "sphere": up - front + side,
        "distant": front + 2 * up - side,
    }[kind]
    distance = 3 * radius
    path = f"/Shot/Lights/{kind.capitalize()}"
    if kind == "distant":
        light = UsdLux.DistantLight.Define(stage, path)
        light.GetAngleAttr().Set(1.0)
        light.GetIntensityAttr().Set(math.pi)
    elif kind == "rect":
        light = UsdLux.RectLight.Define(stage, path)
        light.GetWidthAttr().Set(float(radius)), light.GetHeightAttr().Set(float(radius))
        light.GetIntensityAttr().Set(math.pi * distance**2 / radius**2)
    elif kind == "disk":
        light = UsdLux.DiskLight.Define(stage, path)
        light.GetRadiusAttr().Set(float(0.5 * radius))
        light.GetIntensityAttr().Set(distance**2 / (0.5 * radius) ** 2)
    else:
        light = UsdLux.SphereLight.Define(stage, path)
        light.GetRadiusAttr().Set(float(0.2 * radius))
        light.GetIntensityAttr().Set(distance**2 / (0.2 * radius) ** 2)
    _look_at(light.GetPrim(), centre + place.GetNormalized() * distance, centre, up)
