"""UsdLux lights -> ir.Light (docs/conventions.md "Lights" has the definitions and choices).

radiance = intensity * 2^exposure * color (* blackbody RGB when enableColorTemperature),
divided by the world-space area at frame 0 when `normalize` is on (rect, disk, sphere).
UsdLux.ShapingAPI on rect, disk, sphere and point lights becomes ir.Shaping (load_shaping);
DomeLight / DomeLight_1 are read by usd/dome.py; PortalLight is ignored and recorded.
"""

from __future__ import annotations

import numpy as np
from pxr import Usd, UsdLux

from core.ir import Light, SceneError, Shaping

from ..blackbody import blackbody_rgb
from .dome import load_dome
from .stage import StageContext

SUPPORTED = {
    "RectLight": "rect",
    "DiskLight": "disk",
    "SphereLight": "sphere",
    "DistantLight": "distant",
    "DomeLight": "dome",
    "DomeLight_1": "dome",
}
IGNORED = {
    "PortalLight": "portal lights only guide a dome's sampling in UsdLux: ignored, the "
    "dome is sampled by its own texture"
}


def is_light(prim: Usd.Prim) -> bool:
    return prim.HasAPI(UsdLux.LightAPI) or prim.IsA(UsdLux.BoundableLightBase) or prim.IsA(UsdLux.NonboundableLightBase)


def _scalar(ctx: StageContext, prim, attr, name: str, *, positive: bool = False, nonnegative: bool = False) -> float:
    value = ctx.value(prim, attr, name)
    path = str(prim.GetPath())
    if value is None:
        raise SceneError(path, name, "has no value")
    value = float(value)
    if not np.isfinite(value):
        raise SceneError(path, name, f"{value} is not finite")
    if positive and value <= 0:
        raise SceneError(path, name, f"{value} must be > 0 (a light needs a nonzero area)")
    if nonnegative and value < 0:
        raise SceneError(path, name, f"{value} must be >= 0")
    return value


def base_radiance(ctx: StageContext, prim) -> np.ndarray:
    """intensity * 2^exposure * color * (blackbody RGB): before any normalisation."""
    path = str(prim.GetPath())
    api = UsdLux.LightAPI(prim)
    intensity = _scalar(ctx, prim, api.GetIntensityAttr(), "inputs:intensity", nonnegative=True)
    exposure = _scalar(ctx, prim, api.GetExposureAttr(), "inputs:exposure")
    colour = np.array(ctx.value(prim, api.GetColorAttr(), "inputs:color"), dtype=np.float64)
    if colour.shape != (3,) or not np.all(np.isfinite(colour)) or np.any(colour < 0):
        raise SceneError(path, "inputs:color", f"{colour.tolist()} must be 3 finite values >= 0")
    radiance = intensity * 2.0**exposure * colour
    if ctx.value(prim, api.GetEnableColorTemperatureAttr(), "inputs:enableColorTemperature"):
        kelvin = _scalar(ctx, prim, api.GetColorTemperatureAttr(), "inputs:colorTemperature", positive=True)
        radiance = radiance * blackbody_rgb(kelvin)
    if not np.all(np.isfinite(radiance)):
        raise SceneError(path, "inputs:exposure", "intensity * 2^exposure overflows")
    return radiance


def _check_unsupported(ctx: StageContext, prim) -> str:
    path, type_name = str(prim.GetPath()), str(prim.GetTypeName())
    if type_name in IGNORED:
        ctx.approximate(type_name, path, IGNORED[type_name])
        return ""
    if type_name not in SUPPORTED:
        shown = type_name or "untyped prim with LightAPI"
        raise SceneError(
            path,
            None,
            f"unsupported light type {shown!r} (supported: RectLight, DiskLight, SphereLight, DistantLight, DomeLight)",
        )
    filters = UsdLux.LightAPI(prim).GetFiltersRel()
    if filters and filters.GetTargets():
        raise SceneError(path, "light:filters", "light filters are not supported")
    if SUPPORTED[type_name] != "dome":
        attr = prim.GetAttribute("inputs:texture:file")
        if attr and attr.HasAuthoredValue() and str(ctx.value(prim, attr).path):
            raise SceneError(path, "inputs:texture:file", "textured lights other than a DomeLight are not supported")
    diffuse = _scalar(ctx, prim, UsdLux.LightAPI(prim).GetDiffuseAttr(), "inputs:diffuse")
    if diffuse != 1.0:
        raise SceneError(path, "inputs:diffuse", f"{diffuse}: only 1 is supported (diffuse-only BRDF)")
    return SUPPORTED[type_name]


def _area_scale(m: np.ndarray) -> tuple[float, float, float]:
    """Lengths of the local X, Y, Z axes in world space (the transform's scale)."""
    sx, sy, sz = np.linalg.norm(m[:3, :3], axis=0)
    return float(sx), float(sy), float(sz)


def load_light(ctx: StageContext, prim) -> Light | None:
    """The IR light of a UsdLux prim, or None for a light that is ignored (and recorded)."""
    kind = _check_unsupported(ctx, prim)
    if not kind:
        return None
    light = _load_shape(ctx, prim, kind)
    shaping = load_shaping(ctx, prim, light.type)
    if shaping is not None:
        light.shaping = shaping
    return light


def _load_shape(ctx: StageContext, prim, kind: str) -> Light:
    path = str(prim.GetPath())
    radiance = base_radiance(ctx, prim)
    if kind == "dome":
        return load_dome(ctx, prim, radiance)
    normalize = bool(ctx.value(prim, UsdLux.LightAPI(prim).GetNormalizeAttr(), "inputs:normalize"))
    to_world = ctx.to_world(prim)
    m0 = to_world[0]
    if kind == "rect":
        light = UsdLux.RectLight(prim)
        w = _scalar(ctx, prim, light.GetWidthAttr(), "inputs:width", positive=True)
        h = _scalar(ctx, prim, light.GetHeightAttr(), "inputs:height", positive=True)
        area = float(np.linalg.norm(np.cross(m0[:3, :3] @ [w, 0, 0], m0[:3, :3] @ [0, h, 0])))
        _check_area(path, area)
        return Light(path, "rect", to_world, radiance / area if normalize else radiance, width=w, height=h)
    if kind == "disk":
        r = _scalar(ctx, prim, UsdLux.DiskLight(prim).GetRadiusAttr(), "inputs:radius", positive=True)
        area = float(np.pi * np.linalg.norm(np.cross(m0[:3, :3] @ [r, 0, 0], m0[:3, :3] @ [0, r, 0])))
        _check_area(path, area)
        return Light(path, "disk", to_world, radiance / area if normalize else radiance, radius=r)
    if kind == "sphere":
        sphere = UsdLux.SphereLight(prim)
        r = _scalar(ctx, prim, sphere.GetRadiusAttr(), "inputs:radius", nonnegative=True)
        as_point = bool(ctx.value(prim, sphere.GetTreatAsPointAttr(), "treatAsPoint"))
        r_world = r * float(np.mean(_area_scale(m0)))  # as emitters.py measures a sphere
        if r == 0.0:
            # No area to emit from: read intensity * 2^exposure * color directly as W/sr.
            return Light(path, "point", to_world, radiance)
        area = 4.0 * np.pi * r_world**2
        _check_area(path, area, "inputs:radius")
        if normalize:
            radiance = radiance / area
        if as_point:
            # The sphere seen from afar: intensity = radiance * projected area (pi r^2).
            return Light(path, "point", to_world, radiance * np.pi * r_world**2)
        return Light(path, "sphere", to_world, radiance, radius=r)
    # distant
    angle = _scalar(ctx, prim, UsdLux.DistantLight(prim).GetAngleAttr(), "inputs:angle", nonnegative=True)
    if angle >= 180.0:
        raise SceneError(path, "inputs:angle", f"{angle} degrees: must be < 180")
    if angle > 0.0 and normalize:
        solid_angle = 2.0 * np.pi * (1.0 - np.cos(np.radians(angle) / 2.0))
        radiance = radiance / solid_angle  # so the irradiance at normal incidence is `intensity`
    return Light(path, "distant", to_world, radiance, angle_deg=angle)


def _check_area(path: str, area: float, attribute: str = "xformOp") -> None:
    if not np.isfinite(area) or area <= 0:
        raise SceneError(path, attribute, f"world-space area {area} must be > 0 (check the scale)")


def load_shaping(ctx: StageContext, prim, light_type: str):
    """UsdLux.ShapingAPI as the schema defines it (docs/conventions.md "Lights"), or None.

    Meaningless on a distant or dome light: ignored there and recorded. IES profiles: ignored
    and recorded (the cone and focus still apply)."""
    if not prim.HasAPI(UsdLux.ShapingAPI):
        return None
    path = str(prim.GetPath())
    if light_type in ("distant", "dome"):
        ctx.approximate(
            "ShapingAPI on a distant or dome light",
            path,
            "UsdLux.ShapingAPI on a DistantLight or DomeLight has no meaning: ignored",
        )
        return None
    api = UsdLux.ShapingAPI(prim)
    ies = api.GetShapingIesFileAttr()
    if ies and ies.HasAuthoredValue() and str(ctx.value(prim, ies).path):
        ctx.approximate(
            "IES profile",
            path,
            "shaping:ies:file (IES profiles) ignored: the light keeps its cone and focus shaping only",
            "inputs:shaping:ies:file",
        )
    angle = _scalar(ctx, prim, api.GetShapingConeAngleAttr(), "inputs:shaping:cone:angle")
    softness = _scalar(ctx, prim, api.GetShapingConeSoftnessAttr(), "inputs:shaping:cone:softness")
    focus = _scalar(ctx, prim, api.GetShapingFocusAttr(), "inputs:shaping:focus")
    tint = np.array(ctx.value(prim, api.GetShapingFocusTintAttr(), "inputs:shaping:focusTint"), dtype=np.float64)
    if tint.shape != (3,) or not np.all(np.isfinite(tint)):
        raise SceneError(path, "inputs:shaping:focusTint", f"{tint.tolist()} must be 3 finite values")
    # The schema's own rules: softness outside [0, 1] is clamped, focus < 0 ignored; an angle
    # below 0 restricts everything (no emission), above 180 restricts nothing.
    return Shaping(
        cone_angle_deg=float(np.clip(angle, 0.0, 180.0)),
        cone_softness=float(np.clip(softness, 0.0, 1.0)),
        focus=max(focus, 0.0),
        focus_tint=tint,
    )
