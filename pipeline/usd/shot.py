"""`visreuse scenes shot`: put an asset (often unlit and without a camera) into a lit shot.

A new stage takes the whole asset as its sublayer (every root prim, the asset's own sublayers,
lights and ground), keeps its upAxis, metersPerUnit and time codes (layer metadata does not
compose), frames the bounds of its geometry (UsdGeom.BBoxCache; not of its lights) with a
camera looking at it from the front and above, and names camera and resolution in a
UsdRender.Settings prim. The asset's own lights are kept; a light rig of the chosen kinds,
sized and placed from the bounds, is added when the asset has none, or replaces them
(deactivated in the shot's layer) with `replace_lights`.
The lights' intensities give an irradiance of about pi at the asset's centre (a white surface
facing the light shows radiance about 1).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

from pxr import Gf, Usd, UsdGeom, UsdLux, UsdRender

from core.ir import SceneError

LIGHT_KINDS = ("rect", "distant", "sphere", "disk")
FOCAL_MM, VERTICAL_APERTURE_MM = 35.0, 20.25


@dataclass
class Shot:
    """What `make_shot` wrote and kept, for the command to say."""

    out: str
    roots: list[str]  # the asset's root prims, all in the shot
    asset_lights: list[str]  # the asset's own lights (kept, or deactivated by replace_lights)
    rig: list[str]  # the lights the shot added
    replaced: bool


def make_shot(
    asset: str | Path,
    out: str | Path,
    lights: tuple[str, ...] = ("rect",),
    resolution: tuple[int, int] = (640, 360),
    replace_lights: bool = False,
) -> Shot:
    asset, out = Path(asset), Path(out)
    unknown = [k for k in lights if k not in LIGHT_KINDS]
    if unknown or not lights:
        raise SceneError(str(out), "lights", f"{','.join(lights)!r}: choose from {', '.join(LIGHT_KINDS)}")
    source = Usd.Stage.Open(str(asset)) if asset.is_file() else None
    if source is None:
        raise SceneError(str(asset), None, "no such file or not a USD stage")
    roots = [str(p.GetPath()) for p in source.GetPseudoRoot().GetChildren()]
    if not roots:
        raise SceneError(str(asset), None, "the asset has no root prim")
    out.parent.mkdir(parents=True, exist_ok=True)
    stage = Usd.Stage.CreateNew(str(out))
    stage.GetRootLayer().subLayerPaths.append(os.path.relpath(asset.resolve(), out.resolve().parent))
    _copy_stage_metadata(source, stage)
    centre, radius = _bounds(stage, asset)
    own = [
        str(p.GetPath())
        for p in stage.Traverse()
        if p.HasAPI(UsdLux.LightAPI) or p.IsA(UsdLux.BoundableLightBase) or p.IsA(UsdLux.NonboundableLightBase)
    ]
    shot = UsdGeom.Xform.Define(stage, "/Shot")
    if not stage.HasDefaultPrim():
        stage.SetDefaultPrim(shot.GetPrim())
    up, front = _up_and_front(stage.GetMetadata("upAxis"))
    aspect = resolution[0] / resolution[1]
    _camera(stage, centre, radius, up, front, aspect)
    rig: list[str] = []
    if replace_lights or not own:
        for path in own:
            stage.OverridePrim(path).SetActive(False)
        rig = [_light(stage, kind, centre, radius, up, front) for kind in lights]
    settings = UsdRender.Settings.Define(stage, "/Render/Settings")
    settings.GetResolutionAttr().Set(Gf.Vec2i(*resolution))
    settings.GetCameraRel().SetTargets(["/Shot/Camera"])
    stage.SetMetadata("renderSettingsPrimPath", "/Render/Settings")
    stage.GetRootLayer().Save()
    return Shot(str(out), roots, own, rig, bool(own) and replace_lights)


def _copy_stage_metadata(source: Usd.Stage, stage: Usd.Stage) -> None:
    """A sublayer's layer metadata does not compose: the shot states the asset's own."""
    up_axis = UsdGeom.GetStageUpAxis(source)
    if up_axis == "X":  # exported by some DCCs; UsdGeom.SetStageUpAxis refuses it (Y | Z only)
        stage.SetMetadata("upAxis", "X")
    else:
        UsdGeom.SetStageUpAxis(stage, up_axis)
    UsdGeom.SetStageMetersPerUnit(stage, UsdGeom.GetStageMetersPerUnit(source))
    stage.SetFramesPerSecond(source.GetFramesPerSecond())
    stage.SetTimeCodesPerSecond(source.GetTimeCodesPerSecond())
    if source.HasAuthoredTimeCodeRange():
        stage.SetStartTimeCode(source.GetStartTimeCode())
        stage.SetEndTimeCode(source.GetEndTimeCode())


def _up_and_front(up_axis: str) -> tuple[Gf.Vec3d, Gf.Vec3d]:
    """The stage's up direction and the side the camera looks from, in stage coordinates: the
    loader turns each up axis to +Y and these two to +Y and +Z (docs/conventions.md)."""
    if up_axis == "Z":
        return Gf.Vec3d(0, 0, 1), Gf.Vec3d(0, -1, 0)
    if up_axis == "X":
        return Gf.Vec3d(1, 0, 0), Gf.Vec3d(0, 0, 1)
    return Gf.Vec3d(0, 1, 0), Gf.Vec3d(0, 0, 1)


def _bounds(stage, asset) -> tuple[Gf.Vec3d, float]:
    """The bounds of the asset's geometry (gprims and PointInstancers, instance proxies
    included): its lights are boundable too, and a lamp placed far above a small asset framed
    with it leaves the asset a few pixels. An asset of lights alone is framed by their bounds."""
    cache = UsdGeom.BBoxCache(Usd.TimeCode.EarliestTime(), [UsdGeom.Tokens.default_, UsdGeom.Tokens.render])
    box = Gf.Range3d()
    prims = iter(Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies()))
    for prim in prims:
        if prim.IsA(UsdGeom.Gprim) or prim.IsA(UsdGeom.PointInstancer):
            box.UnionWith(cache.ComputeWorldBound(prim).ComputeAlignedRange())
            prims.PruneChildren()  # a PointInstancer's prototypes are placed by its instances
    if box.IsEmpty():
        box = cache.ComputeWorldBound(stage.GetPseudoRoot()).ComputeAlignedRange()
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


def _light(stage, kind: str, centre, radius, up, front) -> str:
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
    return path
