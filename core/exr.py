"""Read a render's EXR (docs/interchange.md "Render output") into numpy arrays."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import OpenImageIO as oiio


@dataclass
class Frame:
    rgb: np.ndarray  # (H, W, 3) float32, linear Rec.709
    var: np.ndarray | None = None  # (H, W, 3) variance of the mean (reference)
    aux: dict[str, np.ndarray] = field(default_factory=dict)  # "vbar", "W", "M", "albedo.R", ...: (H, W)
    attributes: dict = field(default_factory=dict)  # visreuse:* header attributes

    @property
    def albedo(self) -> np.ndarray | None:
        """(H, W, 3): the primary hit's albedo (aux.albedo.R/G/B), None where the frame has none."""
        return _stacked(self.aux, ALBEDO)

    @property
    def normal(self) -> np.ndarray | None:
        """(H, W, 3): the primary hit's world-space normal, facing the camera (aux.normal.X/Y/Z)."""
        return _stacked(self.aux, NORMAL)


# The denoiser's auxiliary images, 3 aux channels each (docs/interchange.md "Render output").
ALBEDO = ("albedo.R", "albedo.G", "albedo.B")
NORMAL = ("normal.X", "normal.Y", "normal.Z")


def _stacked(aux: dict[str, np.ndarray], names: tuple[str, ...]) -> np.ndarray | None:
    if not all(n in aux for n in names):
        return None
    return np.stack([aux[n] for n in names], axis=-1)


def aux_images(albedo: np.ndarray, normal: np.ndarray) -> dict[str, np.ndarray]:
    """(H, W, 3) albedo and normal as the aux planes write_exr takes."""
    return {n: albedo[..., c] for c, n in enumerate(ALBEDO)} | {n: normal[..., c] for c, n in enumerate(NORMAL)}


class ImageReadError(ValueError):
    pass


def read_exr(path: str | Path) -> Frame:
    path = str(path)
    inp = oiio.ImageInput.open(path)
    if inp is None:
        raise ImageReadError(f"{path}: cannot open ({oiio.geterror()})")
    try:
        spec = inp.spec()
        pixels = inp.read_image(0, 0, 0, spec.nchannels, oiio.FLOAT)
    finally:
        inp.close()
    if pixels is None:
        raise ImageReadError(f"{path}: cannot read pixels")
    pixels = np.asarray(pixels, dtype=np.float32).reshape(spec.height, spec.width, spec.nchannels)
    names = list(spec.channelnames)
    index = {n: i for i, n in enumerate(names)}

    def stack(keys):
        if all(k in index for k in keys):
            return np.stack([pixels[..., index[k]] for k in keys], axis=-1)
        return None

    rgb = stack(["R", "G", "B"])
    if rgb is None:
        raise ImageReadError(f"{path}: no R, G, B channels (has {', '.join(names)})")
    aux = {n.split(".", 1)[1]: pixels[..., i] for n, i in index.items() if n.startswith("aux.")}
    attributes = {}
    for attr in spec.extra_attribs:
        if attr.name.startswith("visreuse:"):
            value = attr.value
            if attr.name == "visreuse:params" and isinstance(value, str):
                try:
                    value = json.loads(value)
                except json.JSONDecodeError:
                    pass
            attributes[attr.name.split(":", 1)[1]] = value
    return Frame(rgb, stack(["var.R", "var.G", "var.B"]), aux, attributes)


def write_exr(
    path: str | Path,
    rgb: np.ndarray,
    var: np.ndarray | None = None,
    aux: dict[str, np.ndarray] | None = None,
    attributes: dict | None = None,
) -> None:
    """Write a frame in the render-output layout (the Mitsuba backend, tests and test backends)."""
    planes, names = [rgb[..., c] for c in range(3)], ["R", "G", "B"]
    if var is not None:
        planes += [var[..., c] for c in range(3)]
        names += ["var.R", "var.G", "var.B"]
    for k, v in (aux or {}).items():
        planes.append(v)
        names.append(f"aux.{k}")
    data = np.ascontiguousarray(np.stack(planes, axis=-1), dtype=np.float32)
    h, w, n = data.shape
    spec = oiio.ImageSpec(w, h, n, oiio.FLOAT)
    spec.channelnames = tuple(names)
    # Uncompressed, as the native binaries write (native_common/exr_output.cpp says why):
    # OpenImageIO's default ZIP cost a Mitsuba frame ~18 ms to write at 320x180, none ~6.
    spec.attribute("compression", "none")
    for k, v in (attributes or {}).items():
        spec.attribute(f"visreuse:{k}", json.dumps(v) if isinstance(v, (dict, list)) else v)
    out = oiio.ImageOutput.create(str(path))
    if out is None or not out.open(str(path), spec):
        raise ImageReadError(f"{path}: cannot write ({oiio.geterror()})")
    out.write_image(data)
    out.close()
