"""UsdLux lights -> ir.Light (docs/conventions.md "Lights" has the definitions and choices).

radiance = intensity * 2^exposure * color (* blackbody RGB when enableColorTemperature),
divided by the world-space area at frame 0 when `normalize` is on (rect, disk, sphere).
UsdLux.ShapingAPI on rect, disk, sphere and point lights becomes ir.Shaping (load_shaping);
DomeLight / DomeLight_1 are read by usd/dome.py; PortalLight is ignored and recorded.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pxr import Sdf, Usd, UsdLux

from core.ir import Light, Mesh, SceneError, Shaping
from core.light_links import MAX_GROUPS, mesh_key

from ..blackbody import blackbody_rgb
from .dome import load_dome
from .stage import StageContext
from .texture import read_image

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


LIGHT_FILTERS_IGNORED = "light filters and light blockers are ignored: the light shines unfiltered"


def is_light(prim: Usd.Prim) -> bool:
    return prim.HasAPI(UsdLux.LightAPI) or prim.IsA(UsdLux.BoundableLightBase) or prim.IsA(UsdLux.NonboundableLightBase)


def _scalar(
    ctx: StageContext, prim, attr, name: str, *, positive: bool = False, nonnegative: bool = False, time=None
) -> float:
    """A validated number: at `time` when given (read as authored there), else the first frame's
    (a time-sampled one recorded, pipeline/usd/stage.py)."""
    value = ctx.value(prim, attr, name) if time is None else attr.Get(time)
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


def _radiance_inputs(prim) -> list:
    api = UsdLux.LightAPI(prim)
    return [
        api.GetIntensityAttr(),
        api.GetExposureAttr(),
        api.GetColorAttr(),
        api.GetEnableColorTemperatureAttr(),
        api.GetColorTemperatureAttr(),
        api.GetDiffuseAttr(),
    ]


def light_radiance(ctx: StageContext, prim) -> np.ndarray:
    """base_radiance at every frame when an input of it is time-sampled ((F, 3): a parameter
    sweep, a flicker, exactly as xforms are), else (3,)."""
    if not any(a and a.ValueMightBeTimeVarying() for a in _radiance_inputs(prim)):
        return base_radiance(ctx, prim, ctx.t0)
    frames = np.stack([base_radiance(ctx, prim, t) for t in ctx.times])
    return frames if not np.array_equal(frames, np.broadcast_to(frames[:1], frames.shape)) else frames[0]


def base_radiance(ctx: StageContext, prim, time) -> np.ndarray:
    """intensity * 2^exposure * color * (blackbody RGB) * diffuse at `time`: before any
    normalisation."""
    path = str(prim.GetPath())
    api = UsdLux.LightAPI(prim)
    intensity = _scalar(ctx, prim, api.GetIntensityAttr(), "inputs:intensity", nonnegative=True, time=time)
    exposure = _scalar(ctx, prim, api.GetExposureAttr(), "inputs:exposure", time=time)
    colour = np.array(api.GetColorAttr().Get(time), dtype=np.float64)
    if colour.shape != (3,) or not np.all(np.isfinite(colour)) or np.any(colour < 0):
        raise SceneError(path, "inputs:color", f"{colour.tolist()} must be 3 finite values >= 0")
    diffuse = _scalar(ctx, prim, api.GetDiffuseAttr(), "inputs:diffuse", nonnegative=True, time=time)
    radiance = intensity * 2.0**exposure * colour * diffuse
    if api.GetEnableColorTemperatureAttr().Get(time):
        kelvin = _scalar(ctx, prim, api.GetColorTemperatureAttr(), "inputs:colorTemperature", positive=True, time=time)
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
        ctx.approximate("light filter", path, LIGHT_FILTERS_IGNORED, "light:filters")
    diffuse = UsdLux.LightAPI(prim).GetDiffuseAttr()
    if diffuse.HasAuthoredValue() and any(diffuse.Get(t) != 1.0 for t in ctx.times):
        ctx.approximate(
            "diffuse multiplier",
            path,
            "inputs:diffuse scales the light's whole emission (every surface is diffuse), also where the camera sees it",
            "inputs:diffuse",
        )
    return SUPPORTED[type_name]


def _area_scale(m: np.ndarray) -> tuple[float, float, float]:
    """Lengths of the local X, Y, Z axes in world space (the transform's scale)."""
    sx, sy, sz = np.linalg.norm(m[:3, :3], axis=0)
    return float(sx), float(sy), float(sz)


def linked(collection) -> bool:
    """Whether a light's lightLink / shadowLink collection restricts anything (the schema's
    default includes the whole stage: includeRoot true, nothing excluded)."""
    include_root = collection.GetIncludeRootAttr().Get()
    excludes = collection.GetExcludesRel().GetTargets()
    expression = collection.GetMembershipExpressionAttr()
    has_expression = bool(expression and expression.HasAuthoredValue() and str(expression.Get() or ""))
    return include_root is False or bool(excludes) or has_expression


LINK_QUERIES = "light link queries"  # StageContext.cache key: light prim path -> membership query


def _record_linking(ctx: StageContext, prim) -> None:
    """A restricted lightLink is kept as its membership query (the loader decides each mesh's
    membership once every mesh is known, link_meshes); a restricted shadowLink is recorded."""
    api = UsdLux.LightAPI(prim)
    path = str(prim.GetPath())
    if linked(api.GetLightLinkCollectionAPI()):
        ctx.cache.setdefault(LINK_QUERIES, {})[path] = api.GetLightLinkCollectionAPI().ComputeMembershipQuery()
    if linked(api.GetShadowLinkCollectionAPI()):
        ctx.approximate(
            "shadow linking",
            path,
            "shadow linking (collection:shadowLink) is not applied: every surface casts the light's shadows",
            "collection:shadowLink",
        )


def load_light(ctx: StageContext, prim) -> Light | None:
    """The IR light of a UsdLux prim, or None for a light that is ignored (and recorded)."""
    kind = _check_unsupported(ctx, prim)
    if not kind:
        return None
    _record_linking(ctx, prim)
    light = _animated_shape(ctx, prim, kind) if _shape_varies(ctx, prim, kind) else _load_shape(ctx, prim, kind)
    if light.radiance.ndim == 2:  # time-sampled inputs: frame 0's radiance and every frame's
        light.radiance_frames, light.radiance = light.radiance, light.radiance[0]
    shaping = load_shaping(ctx, prim, light.type)
    if shaping is not None:
        light.shaping = shaping
    return light


SHAPE_INPUTS = {"rect": ("inputs:width", "inputs:height"), "disk": ("inputs:radius",), "sphere": ("inputs:radius",)}
SHAPE_INPUTS["distant"] = ("inputs:angle",)


def _shape_varies(ctx: StageContext, prim, kind: str) -> bool:
    """Whether a shape input (width, height, radius, angle) takes another value at some frame."""
    for name in SHAPE_INPUTS.get(kind, ()):
        attr = prim.GetAttribute(name)
        if attr and attr.ValueMightBeTimeVarying() and len({attr.Get(t) for t in ctx.times}) > 1:
            return True
    return False


def _animated_shape(ctx: StageContext, prim, kind: str) -> Light:
    """A light whose shape inputs are time-sampled, evaluated at every frame as xforms are: frame
    0's light with every frame's (width, height, radius, angle) in shape_frames and its radiance
    (normalized by that frame's size) in radiance_frames. A light whose kind changes with the
    frame (a sphere's radius reaching 0) keeps frame 0's shape (recorded)."""
    # every frame's radiance and transform read once, not once a frame
    radiance, to_world = light_radiance(ctx, prim), ctx.to_world(prim)
    frames = [_load_shape(ctx, prim, kind, f, radiance, to_world) for f in range(len(ctx.times))]
    first = frames[0]
    if any(l.type != first.type for l in frames):
        ctx.approximate(
            "animated input",
            first.path,
            "a time-sampled light, camera or material input keeps its first frame's value for every frame",
            SHAPE_INPUTS[kind][0],
        )
        return first
    first.shape_frames = np.array([[l.width, l.height, l.radius, l.angle_deg] for l in frames], np.float64)
    first.radiance = np.stack([l.radiance for l in frames])
    return first


def _load_shape(ctx: StageContext, prim, kind: str, frame: int | None = None, radiance=None, to_world=None) -> Light:
    """The light at `frame` (its shape inputs read at that time code), or as the first frame has
    it with time-sampled inputs recorded (frame None). radiance, to_world: light_radiance's and
    ctx.to_world's answers where the caller has them."""
    path = str(prim.GetPath())
    radiance = light_radiance(ctx, prim) if radiance is None else radiance
    if frame is not None and radiance.ndim == 2:
        radiance = radiance[frame]
    if kind == "dome":
        return load_dome(ctx, prim, radiance)
    normalize = bool(ctx.value(prim, UsdLux.LightAPI(prim).GetNormalizeAttr(), "inputs:normalize"))
    to_world = ctx.to_world(prim) if to_world is None else to_world
    m0 = to_world[frame or 0]
    time = None if frame is None else ctx.times[frame]
    if kind == "rect":
        light = UsdLux.RectLight(prim)
        w = _scalar(ctx, prim, light.GetWidthAttr(), "inputs:width", positive=True, time=time)
        h = _scalar(ctx, prim, light.GetHeightAttr(), "inputs:height", positive=True, time=time)
        area = float(np.linalg.norm(np.cross(m0[:3, :3] @ [w, 0, 0], m0[:3, :3] @ [0, h, 0])))
        _check_area(path, area)
        radiance = radiance * _texture_mean(ctx, prim)
        return Light(path, "rect", to_world, radiance / area if normalize else radiance, width=w, height=h)
    if kind == "disk":
        r = _scalar(ctx, prim, UsdLux.DiskLight(prim).GetRadiusAttr(), "inputs:radius", positive=True, time=time)
        area = float(np.pi * np.linalg.norm(np.cross(m0[:3, :3] @ [r, 0, 0], m0[:3, :3] @ [0, r, 0])))
        _check_area(path, area)
        return Light(path, "disk", to_world, radiance / area if normalize else radiance, radius=r)
    if kind == "sphere":
        return _sphere(ctx, prim, radiance, normalize, to_world, frame)
    return _distant(ctx, prim, radiance, normalize, to_world, time)


def distant_size_factor(angle_deg: float) -> float:
    """UsdLux's "size factor" of a normalized DistantLight (the UsdLux clarification's
    "Normalizing Distant Lights"): with theta = angle / 2, 1 at theta = 0, pi sin^2(theta) up to
    pi / 2 (the cosine-weighted solid angle of the cone, so the irradiance at normal incidence
    equals `intensity` at any angle), (2 - sin^2(theta)) pi beyond."""
    theta = np.radians(angle_deg) / 2.0
    if theta == 0.0:
        return 1.0
    s2 = float(np.sin(theta) ** 2)
    return float(np.pi * s2) if theta <= np.pi / 2 else float(np.pi * (2.0 - s2))


def _distant(ctx: StageContext, prim, radiance: np.ndarray, normalize: bool, to_world: np.ndarray, time=None) -> Light:
    # The schema defines the angle on [0, 360) and clips it there (360 covers the whole sphere).
    attr = UsdLux.DistantLight(prim).GetAngleAttr()
    angle = float(np.clip(_scalar(ctx, prim, attr, "inputs:angle", time=time), 0.0, 360.0))
    if angle > 0.0 and normalize:
        radiance = radiance / distant_size_factor(angle)
    return Light(str(prim.GetPath()), "distant", to_world, radiance, angle_deg=angle)


def _sphere(
    ctx: StageContext, prim, radiance: np.ndarray, normalize: bool, to_world: np.ndarray, frame: int | None = None
) -> Light:
    """A SphereLight: an emitting sphere, or a point light (radius 0 or treatAsPoint).

    normalize divides the radiance by the world-space area 4 pi r^2, so the sphere's radiant
    intensity is radiance * pi r^2 = intensity / 4 whatever its radius; a point light is that
    limit (radius -> 0), so radius 0 and a tiny radius give the same light. Without normalize a
    radius-0 sphere reads intensity * 2^exposure * color directly as its intensity (W/sr)."""
    path = str(prim.GetPath())
    sphere = UsdLux.SphereLight(prim)
    time = None if frame is None else ctx.times[frame]
    r = _scalar(ctx, prim, sphere.GetRadiusAttr(), "inputs:radius", nonnegative=True, time=time)
    as_point = bool(ctx.value(prim, sphere.GetTreatAsPointAttr(), "treatAsPoint"))
    axes = _area_scale(to_world[frame or 0])
    r_world = r * float(np.mean(axes))  # as core/emitters.py measures a sphere
    if r > 0.0 and not as_point and max(axes) > min(axes) * (1.0 + 1e-6):
        ctx.approximate(
            "ellipsoidal sphere light",
            path,
            "a SphereLight under a non-uniform scale is rendered as a sphere of the mean scaled radius",
            "xformOp:scale",
        )
    if r == 0.0:
        return Light(path, "point", to_world, radiance / 4.0 if normalize else radiance)
    area = 4.0 * np.pi * r_world**2
    _check_area(path, area, "inputs:radius")
    if normalize:
        radiance = radiance / area
    if as_point:
        # The sphere seen from afar: intensity = radiance * projected area (pi r^2).
        return Light(path, "point", to_world, radiance * np.pi * r_world**2)
    return Light(path, "sphere", to_world, radiance, radius=r)


def _texture_mean(ctx: StageContext, prim) -> np.ndarray:
    """A RectLight's inputs:texture:file as its mean linear colour (recorded): the IR's area
    lights emit one radiance. Unreadable or missing: no texture (recorded), as Hydra falls back."""
    attr = prim.GetAttribute("inputs:texture:file")
    asset = ctx.value(prim, attr) if attr and attr.HasAuthoredValue() else None
    if asset is None or not str(asset.path):
        return np.ones(3)
    path = str(prim.GetPath())
    file = asset.resolvedPath or str(Path(prim.GetStage().GetRootLayer().realPath).parent / asset.path)
    pixels = read_image(file) if Path(file).is_file() else None
    if pixels is None or not np.all(np.isfinite(pixels)):
        ctx.approximate(
            "missing light texture",
            path,
            "a light's texture file is missing or unreadable: the light emits its untextured colour",
            "inputs:texture:file",
        )
        return np.ones(3)
    ctx.approximate(
        "textured area light",
        path,
        "a textured RectLight emits its texture's mean colour uniformly",
        "inputs:texture:file",
    )
    rgb = pixels[..., :3] if pixels.shape[-1] >= 3 else np.repeat(pixels[..., :1], 3, axis=-1)
    if getattr(pixels, "integer", False):  # 8/16-bit images are sRGB-encoded (sourceColorSpace auto)
        rgb = np.where(rgb <= 0.04045, rgb / 12.92, ((rgb + 0.055) / 1.055) ** 2.4)
    return np.clip(rgb.reshape(-1, 3).mean(axis=0), 0.0, None).astype(np.float64)


def link_meshes(ctx: StageContext, lights: list[Light], meshes: list[Mesh], vpl: bool) -> None:
    """Each light with a restricted lightLink gets the prim paths of the meshes it illuminates
    (Light.light_link; core/light_links.py says how backends use it). Beyond MAX_GROUPS such
    lights, the rest illuminate every surface (recorded)."""
    queries = ctx.cache.get(LINK_QUERIES, {})
    keys = list(dict.fromkeys(mesh_key(m.path) for m in meshes))
    groups = 0
    for light in lights:
        query = queries.get(mesh_key(light.path))
        if query is None:
            continue
        if groups == MAX_GROUPS:
            ctx.approximate(
                f"light linking beyond {MAX_GROUPS} lights",
                light.path,
                f"only {MAX_GROUPS} lights can be linked: the others illuminate every surface",
                "collection:lightLink",
            )
            continue
        groups += 1
        light.light_link = [k for k in keys if query.IsPathIncluded(Sdf.Path(k))]
    if groups and vpl:
        ctx.approximate(
            "light linking and instant radiosity",
            ctx.path,
            "VPLs deposited by a linked light illuminate every surface (linking applies to direct light)",
            "collection:lightLink",
        )


CYLINDER_SEGMENTS = 32


def cylinder_light_meshes(ctx: StageContext, prim) -> list[Mesh]:
    """A UsdLux CylinderLight as an emissive tube: its side surface (no end caps: the schema's
    cylinder does not emit from them) tessellated into CYLINDER_SEGMENTS outward-facing quads
    about local X, emitting its radiance (divided by the side's world area when normalized).
    Recorded: the tube is a mesh, so it also occludes and the camera sees it."""
    path = str(prim.GetPath())
    light = UsdLux.CylinderLight(prim)
    radius = _scalar(ctx, prim, light.GetRadiusAttr(), "inputs:radius", positive=True)
    length = _scalar(ctx, prim, light.GetLengthAttr(), "inputs:length", positive=True)
    radiance = light_radiance(ctx, prim)
    if radiance.ndim == 2:  # an IR mesh has one emission
        ctx.approximate(
            "animated input",
            path,
            "a time-sampled light, camera or material input keeps its first frame's value for every frame",
            "inputs:intensity",
        )
        radiance = radiance[0]
    to_world = ctx.to_world(prim)
    sx, sy, sz = _area_scale(to_world[0])
    side_area = 2.0 * np.pi * radius * (sy + sz) / 2.0 * length * sx
    _check_area(path, side_area)
    if bool(ctx.value(prim, UsdLux.LightAPI(prim).GetNormalizeAttr(), "inputs:normalize")):
        radiance = radiance / side_area
    ctx.approximate(
        "cylinder light tessellated",
        path,
        f"a CylinderLight is an emissive tube of {CYLINDER_SEGMENTS} quads (it also occludes and is seen)",
    )
    theta = 2.0 * np.pi * np.arange(CYLINDER_SEGMENTS) / CYLINDER_SEGMENTS
    ring = np.stack([np.zeros_like(theta), radius * np.cos(theta), radius * np.sin(theta)], 1)
    positions = np.concatenate([ring + [-length / 2, 0, 0], ring + [length / 2, 0, 0]]).astype(np.float32)
    a, a1 = np.arange(CYLINDER_SEGMENTS), (np.arange(CYLINDER_SEGMENTS) + 1) % CYLINDER_SEGMENTS
    b, b1 = a + CYLINDER_SEGMENTS, a1 + CYLINDER_SEGMENTS
    # (a, a1, b1) winds counter-clockwise seen from outside: the normal points away from the axis
    indices = np.concatenate([np.stack([a, a1, b1], 1), np.stack([a, b1, b], 1)]).astype(np.uint32)
    return [Mesh(path, positions, indices, to_world, np.zeros(3), np.asarray(radiance, np.float64))]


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
