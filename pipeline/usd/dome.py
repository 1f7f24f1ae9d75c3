"""UsdLux DomeLight -> ir.Light(type="dome") (docs/conventions.md "Dome light").

Emitted radiance in direction w = intensity * 2^exposure * color * texel(w), with the texel
looked up in a lat-long map in the dome's local space (the OpenEXR lat-long layout the UsdLux
schema names: +Y is the top pole, longitude 0 looks along +Z, longitude +pi/2 along +X, the
image's left edge is longitude +pi, its top row latitude +pi/2). No texture: constant radiance.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pxr import UsdGeom, UsdLux

from core.ir import Light, SceneError

from .stage import StageContext

MAX_WIDTH = 1024  # larger maps are filtered down (recorded): the sampling tables stay small
# DomeLight_1 poleAxis Z (or "scene" on a Z-up stage): the dome's +Y pole turned onto local +Z.
Y_POLE_TO_Z = np.array([[1.0, 0, 0, 0], [0, 0, -1.0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1.0]])


def load_dome(ctx: StageContext, prim, radiance: np.ndarray) -> Light:
    path = str(prim.GetPath())
    to_world = ctx.to_world(prim) @ _pole_rotation(ctx, prim)
    _check_rotation(ctx, path, to_world[0])
    texture = None
    attr = prim.GetAttribute("inputs:texture:file")
    asset = ctx.value(prim, attr) if attr and attr.HasAuthoredValue() else None
    if asset is not None and str(asset.path):
        file = asset.resolvedPath or str(Path(prim.GetStage().GetRootLayer().realPath).parent / asset.path)
        if _readable(file):
            texture = read_latlong(ctx, prim, file)
        else:  # as Hydra renders it: the dome's own colour, no texture
            ctx.approximate(
                "missing dome texture",
                path,
                "a DomeLight's texture file is missing or unreadable: the dome is its constant colour",
                "inputs:texture:file",
            )
    return Light(path, "dome", to_world, radiance, texture=texture)


def _readable(file: str) -> bool:
    """Whether OpenImageIO can open the file (its error retrieved, so it is not printed again)."""
    import OpenImageIO as oiio

    if not Path(file).is_file():
        return False
    inp = oiio.ImageInput.open(file)
    if inp is None:
        oiio.geterror()
        return False
    inp.close()
    return True


def _pole_rotation(ctx: StageContext, prim) -> np.ndarray:
    if not prim.IsA(UsdLux.DomeLight_1):
        return np.eye(4)
    pole = str(ctx.value(prim, prim.GetAttribute("poleAxis"), "poleAxis") or "scene")
    z_up = UsdGeom.GetStageUpAxis(prim.GetStage()) == UsdGeom.Tokens.z
    return Y_POLE_TO_Z if pole == "Z" or (pole == "scene" and z_up) else np.eye(4)


def _check_rotation(ctx: StageContext, path: str, m: np.ndarray) -> None:
    axes = m[:3, :3] / np.linalg.norm(m[:3, :3], axis=0)
    if not np.allclose(axes.T @ axes, np.eye(3), atol=1e-4):
        ctx.approximate(
            "dome shear",
            path,
            "a DomeLight's sheared or non-uniformly scaled transform: only the normalised axes orient the dome",
            "xformOp",
        )


def read_latlong(ctx: StageContext, prim, file: str) -> np.ndarray:
    """(H, W, 3) float32 linear texels, filtered to at most MAX_WIDTH wide (recorded)."""
    import OpenImageIO as oiio

    path = str(prim.GetPath())
    buf = oiio.ImageBuf(file)
    if buf.has_error or not Path(file).is_file():
        raise SceneError(path, "inputs:texture:file", f"cannot read {file}: {buf.geterror() or 'no such file'}")
    spec = buf.spec()
    fmt = str(ctx.value(prim, prim.GetAttribute("inputs:texture:format"), "inputs:texture:format") or "automatic")
    if spec.width > MAX_WIDTH:
        h = max(1, round(spec.height * MAX_WIDTH / spec.width))
        buf = oiio.ImageBufAlgo.resize(buf, roi=oiio.ROI(0, MAX_WIDTH, 0, h, 0, 1, 0, spec.nchannels))
        ctx.approximate(
            "dome texture filtered",
            path,
            f"dome textures wider than {MAX_WIDTH} texels are filtered down to that width",
            "inputs:texture:file",
        )
    pixels = np.asarray(buf.get_pixels(oiio.FLOAT), dtype=np.float32)
    if pixels.ndim == 2:
        pixels = pixels[:, :, None]
    pixels = pixels[:, :, :3] if pixels.shape[2] >= 3 else np.repeat(pixels[:, :, :1], 3, axis=2)
    if spec.getattribute("oiio:ColorSpace") in ("sRGB", "srgb_rec709_scene"):
        pixels = np.where(pixels <= 0.04045, pixels / 12.92, ((pixels + 0.055) / 1.055) ** 2.4)
    if not np.all(np.isfinite(pixels)) or np.any(pixels < 0):
        raise SceneError(path, "inputs:texture:file", f"{file}: texels must be finite and >= 0")
    if fmt not in ("automatic", "latlong"):
        # mirroredBall, angular, cubeMapVerticalCross: not mapped; the dome keeps the map's mean.
        ctx.approximate(
            "dome texture format",
            path,
            f"dome texture format {fmt!r} is not mapped: the dome is a constant of the texture's mean",
            "inputs:texture:format",
        )
        return pixels.reshape(-1, 3).mean(axis=0).reshape(1, 1, 3).astype(np.float32)
    if fmt == "automatic" and pixels.shape[1] != 2 * pixels.shape[0]:
        ctx.approximate(
            "dome texture not 2:1",
            path,
            "a dome texture with format 'automatic' that is not 2:1 is read as lat-long",
            "inputs:texture:format",
        )
    return np.ascontiguousarray(pixels, dtype=np.float32)
