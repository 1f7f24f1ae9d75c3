"""The render camera: which one (argument, UsdRender.Settings `camera`, else the first found) and
its vertical field of view once its aperture is conformed to the image's aspect ratio.

The image's aspect is (width / height) * pixelAspectRatio; the aperture's is horizontalAperture /
verticalAperture. When they differ, aspectRatioConformPolicy says which aperture gives way
(USD's CameraUtilConformWindow semantics; the fallback is expandAperture). The IR renders
square pixels, so a pixelAspectRatio other than 1 and adjustPixelAspectRatio are recorded.
"""

from __future__ import annotations

import numpy as np
from pxr import UsdGeom, UsdRender

from core.ir import Camera, SceneError

from .stage import StageContext

SHOT_HINT = (
    "put the asset into a lit shot with `visreuse scenes shot ASSET --out shot.usda` "
    "(a camera framing it and a light rig)"
)


def render_settings(stage) -> UsdRender.Settings | None:
    wanted = stage.GetMetadata("renderSettingsPrimPath")
    if wanted:
        settings = UsdRender.Settings(stage.GetPrimAtPath(wanted))
        if settings:
            return settings
    return next((UsdRender.Settings(p) for p in stage.Traverse() if p.IsA(UsdRender.Settings)), None)


def render_product(stage) -> UsdRender.Product | None:
    """The first UsdRender.Product the Settings' `products` name: its camera and resolution, where
    authored, override the Settings' (UsdRender's own rule)."""
    settings = render_settings(stage)
    targets = settings.GetProductsRel().GetTargets() if settings else []
    product = UsdRender.Product(stage.GetPrimAtPath(targets[0])) if targets else None
    return product if product else None


def render_camera(stage) -> str | None:
    """The render camera's path: the first product's camera, else the Settings' (None: unnamed)."""
    for source in (render_product(stage), render_settings(stage)):
        targets = source.GetCameraRel().GetTargets() if source else []
        if targets:
            return str(targets[0])
    return None


def camera_prim(ctx: StageContext, cameras: list, wanted: str | None):
    if wanted is None:
        wanted = render_camera(ctx.stage)
        settings = render_settings(ctx.stage)
        products = settings.GetProductsRel().GetTargets() if settings else []
        if settings and len(products) > 1:
            ctx.approximate(
                "render products",
                str(settings.GetPath()),
                "only the first RenderProduct is rendered (its camera and resolution)",
                "products",
            )
    if wanted is not None:
        prim = ctx.stage.GetPrimAtPath(wanted)
        if not prim or not prim.IsA(UsdGeom.Camera):
            found = ", ".join(str(c.GetPath()) for c in cameras) or "none"
            raise SceneError(wanted, None, f"no UsdGeom.Camera at this path (cameras: {found})")
        return prim
    if cameras:
        return cameras[0]
    raise SceneError(ctx.path, None, f"the stage has no UsdGeom.Camera: {SHOT_HINT}")


def load_camera(ctx: StageContext, cameras: list, wanted: str | None, resolution: tuple[int, int]) -> Camera:
    prim = camera_prim(ctx, cameras, wanted)
    path = str(prim.GetPath())
    cam = UsdGeom.Camera(prim)
    projection = ctx.value(prim, cam.GetProjectionAttr())
    if projection not in (UsdGeom.Tokens.perspective, UsdGeom.Tokens.orthographic):
        raise SceneError(path, "projection", f"{projection!r}: expected perspective or orthographic")
    orthographic = projection == UsdGeom.Tokens.orthographic
    near, far = (float(x) * ctx.meters_per_unit for x in ctx.value(prim, cam.GetClippingRangeAttr()))
    if not (np.isfinite(near) and np.isfinite(far) and 0 < near < far):
        raise SceneError(path, "clippingRange", f"({near}, {far}) m must satisfy 0 < near < far")
    _record_unhonoured(ctx, prim, cam)
    lens = np.array([_lens(ctx, prim, cam, t, resolution, orthographic) for t in ctx.times])
    constant = np.array_equal(lens, np.broadcast_to(lens[:1], lens.shape)) and not lens[0, 1:].any()
    return Camera(path, ctx.to_world(prim), float(lens[0, 0]), near, far, None if constant else lens, orthographic)


def _lens(
    ctx: StageContext, prim, cam: UsdGeom.Camera, time, resolution: tuple[int, int], orthographic: bool = False
) -> tuple[float, float, float]:
    """(tan_half_fov_y, shift_x, shift_y) at `time`: focal length, apertures and aperture offsets
    as authored there (a zoom, a shifted lens), the aperture conformed to the image. The offsets
    move the film window: shift = 2 offset / conformed aperture, in units of the half image.
    Orthographic: the first value is the view window's half height, the vertical aperture being
    in tenths of a scene unit there (UsdGeom.Camera, GfCamera's aperture unit)."""
    path = str(prim.GetPath())

    def number(attr, name: str, positive: bool) -> float:
        value = float(attr.Get(time) or 0.0)
        if not np.isfinite(value) or (positive and value <= 0):
            raise SceneError(path, name, f"{value} must be {'> 0' if positive else 'finite'}")
        return value

    focal = number(cam.GetFocalLengthAttr(), "focalLength", True)
    vaperture = number(cam.GetVerticalApertureAttr(), "verticalAperture", True)
    haperture = number(cam.GetHorizontalApertureAttr(), "horizontalAperture", True)
    h_offset = number(cam.GetHorizontalApertureOffsetAttr(), "horizontalApertureOffset", False)
    v_offset = number(cam.GetVerticalApertureOffsetAttr(), "verticalApertureOffset", False)
    vertical = conformed_vertical_aperture(ctx, haperture, vaperture, resolution)
    horizontal = vertical * resolution[0] / resolution[1]
    scale = 0.1 * vertical / 2.0 if orthographic else (vertical / 2.0) / focal
    return scale, 2.0 * h_offset / horizontal, 2.0 * v_offset / vertical


def _record_unhonoured(ctx: StageContext, prim, cam: UsdGeom.Camera) -> None:
    """What a pinhole camera with an instantaneous shutter leaves out,
    recorded by prim and attribute (Hydra delegates without these features render the same)."""
    path = str(prim.GetPath())

    def authored(attr):
        return attr.HasAuthoredValue() and ctx.value(prim, attr) is not None

    fstop = cam.GetFStopAttr()
    if authored(fstop) and float(ctx.value(prim, fstop)) > 0:
        ctx.approximate("depth of field", path, "fStop and focusDistance ignored: a pinhole camera", "fStop")
    opened, closed = cam.GetShutterOpenAttr(), cam.GetShutterCloseAttr()
    if (authored(opened) or authored(closed)) and float(ctx.value(prim, opened) or 0) != float(
        ctx.value(prim, closed) or 0
    ):
        ctx.approximate("motion blur", path, "the shutter interval is ignored: no motion blur", "shutter:close")
    stereo = cam.GetStereoRoleAttr()
    if authored(stereo) and str(ctx.value(prim, stereo)) != "mono":
        ctx.approximate("stereo role", path, "stereoRole is ignored: the camera renders as mono", "stereoRole")


def conformed_vertical_aperture(
    ctx: StageContext, haperture: float, vaperture: float, resolution: tuple[int, int]
) -> float:
    settings = render_settings(ctx.stage)
    policy, pixel_aspect = "expandAperture", 1.0
    where = ctx.path
    if settings:
        # the first product's own values where it authors them (UsdRender: a product overrides)
        product = render_product(ctx.stage)
        policy_attr, aspect_attr = settings.GetAspectRatioConformPolicyAttr(), settings.GetPixelAspectRatioAttr()
        if product and product.GetAspectRatioConformPolicyAttr().HasAuthoredValue():
            policy_attr = product.GetAspectRatioConformPolicyAttr()
        if product and product.GetPixelAspectRatioAttr().HasAuthoredValue():
            aspect_attr = product.GetPixelAspectRatioAttr()
        where = str(aspect_attr.GetPrim().GetPath())
        policy = str(policy_attr.Get() or policy)
        pixel_aspect = float(aspect_attr.Get() or 1.0)
    if not (np.isfinite(pixel_aspect) and pixel_aspect > 0):
        raise SceneError(where, "pixelAspectRatio", f"{pixel_aspect} must be > 0")
    if pixel_aspect != 1.0:
        ctx.approximate(
            "pixel aspect ratio",
            where,
            "pixelAspectRatio != 1 rendered with square "
            "pixels (the field of view is conformed to the non-square image)",
            "pixelAspectRatio",
        )
    image = resolution[0] / resolution[1] * pixel_aspect
    aperture = haperture / vaperture
    if abs(image - aperture) <= 1e-6 * aperture:
        return vaperture
    if policy == "adjustPixelAspectRatio":
        ctx.approximate(
            "conform policy",
            where,
            "adjustPixelAspectRatio needs non-square pixels: conformed with expandAperture",
            "aspectRatioConformPolicy",
        )
        policy = "expandAperture"
    wider = image > aperture
    keep_vertical = {
        "expandAperture": wider,
        "cropAperture": not wider,
        "adjustApertureWidth": True,
        "adjustApertureHeight": False,
    }.get(policy)
    if keep_vertical is None:
        raise SceneError(where, "aspectRatioConformPolicy", f"{policy!r} is not a UsdRender policy")
    return vaperture if keep_vertical else haperture / image
