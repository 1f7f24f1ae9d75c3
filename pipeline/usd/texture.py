"""UsdUVTexture -> ir.Texture: the image read with OpenImageIO, colour space, scale and bias
baked into linear texels (as ir.Texture documents), wrap modes, and the st primvar it reads.

Asset paths resolve through the layer that authored them (string/token-valued ones too);
a texture inside a .usdz package is read out of the (uncompressed) zip. A missing file
renders the shader's `fallback` colour, recorded.
"""

from __future__ import annotations

import os
import tempfile
import zipfile
from pathlib import Path

import numpy as np
from pxr import Sdf, UsdShade

from core.ir import WRAP_MODES, SceneError, Texture

from .stage import StageContext

_FALLBACK = (0.0, 0.0, 0.0, 1.0)  # UsdUVTexture's fallback default


def texture_look(ctx: StageContext, node: UsdShade.Shader, output: str) -> tuple[int, str, bool]:
    """(index into ctx.textures, st primvar name, whether st came from a primvar reader)."""
    path = str(node.GetPath())
    if output not in ("rgb", "r", "g", "b"):
        ctx.approximate("texture channel", path, f"output {output!r} read as rgb", f"outputs:{output}")
    file_path = resolve_asset(ctx, node, "file")
    colour_space = _token(ctx, node, "sourceColorSpace", "auto")
    scale = _vec4(ctx, node, "scale", (1.0, 1.0, 1.0, 1.0))
    bias = _vec4(ctx, node, "bias", (0.0, 0.0, 0.0, 0.0))
    wraps = tuple(_wrap(ctx, node, n) for n in ("wrapS", "wrapT"))
    key = (file_path, colour_space, tuple(scale), tuple(bias), wraps)
    cache = ctx.cache.setdefault("textures", {})
    if key not in cache:
        pixels = read_image(file_path) if file_path else None
        shown = file_path or "(none)"
        if pixels is None:
            fallback = _vec4(ctx, node, "fallback", _FALLBACK)
            ctx.approximate(
                "missing texture",
                path,
                "texture file missing or unreadable: the shader's fallback colour is used",
                "inputs:file",
            )
            pixels = np.array(fallback[:3], np.float32).reshape(1, 1, 3)
        else:
            pixels = _linear(pixels, colour_space, path)
            pixels = pixels * np.asarray(scale[:3], np.float32) + np.asarray(bias[:3], np.float32)
        if not np.all(np.isfinite(pixels)):
            raise SceneError(path, "inputs:file", f"{file_path}: texels are not finite")
        ctx.textures.append(Texture(shown, np.ascontiguousarray(pixels, np.float32), *wraps))
        cache[key] = len(ctx.textures) - 1
    varname, from_reader = _st_primvar(ctx, node)
    return cache[key], varname, from_reader


def resolve_asset(ctx: StageContext, node, name: str) -> str | None:
    """The file an asset input names: Sdf.AssetPath's resolved path, or a string/token value
    resolved against the layer that authored it. None when nothing is found."""
    inp = node.GetInput(name)
    if not inp:
        return None
    attrs = inp.GetValueProducingAttributes()
    attr = attrs[0] if attrs else inp.GetAttr()
    value = ctx.value(attr.GetPrim(), attr)
    if value is None:
        return None
    if isinstance(value, Sdf.AssetPath):
        if value.resolvedPath:
            return value.resolvedPath
        text = value.path
    else:
        text = str(value)
    if not text:
        return None
    stack = attr.GetPropertyStack()
    if stack:
        text = stack[0].layer.ComputeAbsolutePath(text)
    return text if (os.path.isfile(text) or "[" in text) else None


def read_image(path: str) -> np.ndarray | None:
    """(H, W, C) float32 texels and whether they were integer-coded, or None if unreadable.
    Row 0 is the top row (OpenImageIO's order, as ir.Texture wants)."""
    import OpenImageIO as oiio

    if path.endswith("]") and "[" in path:  # package-relative: pkg.usdz[inner/tex.png]
        return _read_packaged(path)
    buf = oiio.ImageBuf(path)
    # An error left in the buffer is printed by OpenImageIO when the buffer goes, twice a file:
    # retrieve it (the caller records the approximation in one line instead).
    if buf.has_error:
        buf.geterror()
        return None
    pixels = buf.get_pixels(oiio.FLOAT)
    if buf.has_error or pixels is None or pixels.size == 0:
        buf.geterror()
        return None
    integer = buf.spec().format.basetype not in (oiio.FLOAT, oiio.HALF, oiio.DOUBLE)
    return _Image(np.asarray(pixels, np.float32).reshape(buf.spec().height, buf.spec().width, -1), integer)


class _Image(np.ndarray):
    """Texels that remember whether the file stored integers (sourceColorSpace auto)."""

    integer: bool

    def __new__(cls, array, integer: bool):
        obj = np.asarray(array).view(cls)
        obj.integer = integer
        return obj


def _read_packaged(path: str) -> np.ndarray | None:
    package, inner = path[:-1].split("[", 1)
    try:
        with zipfile.ZipFile(package) as z:
            data = z.read(inner)
    except (OSError, KeyError, zipfile.BadZipFile):
        return None
    with tempfile.TemporaryDirectory(prefix="visreuse-usdz-") as tmp:
        target = Path(tmp) / Path(inner).name
        target.write_bytes(data)
        return read_image(str(target))


def _linear(pixels: np.ndarray, colour_space: str, where: str) -> np.ndarray:
    integer = getattr(pixels, "integer", False)
    rgb = np.asarray(pixels, np.float32)
    channels = rgb.shape[2]
    rgb = np.repeat(rgb[..., :1], 3, axis=2) if channels < 3 else rgb[..., :3]
    if colour_space == "auto":
        colour_space = "sRGB" if integer else "raw"
    if colour_space == "sRGB":
        rgb = np.where(rgb <= 0.04045, rgb / 12.92, ((rgb + 0.055) / 1.055) ** 2.4)
    elif colour_space != "raw":
        raise SceneError(where, "inputs:sourceColorSpace", f"{colour_space!r}: expected raw, sRGB or auto")
    return rgb.astype(np.float32)


def input_value(ctx, node, name: str):
    """An input's value, following connections to material/node-graph interface inputs."""
    inp = node.GetInput(name)
    if not inp:
        return None
    attrs = [a for a in inp.GetValueProducingAttributes() if not UsdShade.Output.IsOutput(a)]
    attr = attrs[0] if attrs else inp.GetAttr()
    return ctx.value(attr.GetPrim(), attr)


def _token(ctx, node, name: str, default: str) -> str:
    value = input_value(ctx, node, name)
    return default if value is None or str(value) == "" else str(value)


def _vec4(ctx, node, name: str, default) -> list[float]:
    value = input_value(ctx, node, name)
    out = [float(v) for v in (default if value is None else value)]
    if len(out) != 4 or not np.all(np.isfinite(out)):
        raise SceneError(str(node.GetPath()), f"inputs:{name}", f"{out} must be 4 finite values")
    return out


def _wrap(ctx, node, name: str) -> str:
    mode = _token(ctx, node, name, "useMetadata")
    if mode == "useMetadata":
        return "repeat"
    if mode not in WRAP_MODES:
        raise SceneError(
            str(node.GetPath()), f"inputs:{name}", f"{mode!r}: expected one of {', '.join(WRAP_MODES)}, useMetadata"
        )
    return mode


def _st_primvar(ctx, node) -> tuple[str, bool]:
    inp = node.GetInput("st")
    if inp:
        for attr in inp.GetValueProducingAttributes():
            if UsdShade.Output.IsOutput(attr):
                reader = UsdShade.Shader(attr.GetPrim())
                if str(reader.GetIdAttr().Get()).startswith("UsdPrimvarReader"):
                    value = input_value(ctx, reader, "varname")
                    return (str(value) if value else "st"), True
    return "st", False
