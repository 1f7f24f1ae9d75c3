"""The report's PNGs (reports.images.write_png, written with a cheaper zlib level and no row
filter) are lossless: decoding one gives back the 8-bit pixels it was given, for renders, false
colour maps and noise (the report writes RGB only)."""

import numpy as np
import OpenImageIO as oiio
import pytest

from reports import images as im


def _decoded(path) -> np.ndarray:
    inp = oiio.ImageInput.open(str(path))
    assert inp is not None, oiio.geterror()
    assert inp.spec().format == oiio.UINT8
    pixels = inp.read_image(oiio.UINT8)
    inp.close()
    return pixels


def _cases() -> dict[str, np.ndarray]:
    rng = np.random.default_rng(7)
    y, x = np.mgrid[0:54, 0:96] / np.array([53.0, 95.0])[:, None, None]
    hdr = np.stack([x * 4, y * 2, np.full_like(x, 0.3)], axis=-1) * rng.gamma(2.0, 0.5, (54, 96, 1))
    rel = (x - 0.5) * 3
    rel[0, :5] = np.nan  # grey where the error is undefined
    return {
        "render": im.tonemapped(hdr, im.auto_exposure(hdr), 0),
        "relative error map": im.relative_error_map(rel),
        "magnitude map": im.magnitude_map(y * 1.5, 1.0),
        "noise": rng.random((54, 96, 3)),
    }


@pytest.mark.parametrize("name", list(_cases()))
def test_png_decodes_to_the_pixels_written(tmp_path, name):
    rgb01 = _cases()[name]
    path = tmp_path / f"{name}.png"
    im.write_png(path, rgb01)
    expected = np.round(np.clip(rgb01, 0, 1) * 255).astype(np.uint8)
    assert np.array_equal(_decoded(path), expected)


def test_a_png_that_cannot_be_written_raises(tmp_path):
    with pytest.raises(OSError, match="cannot write a PNG"):
        im.write_png(tmp_path / "gone" / "x.png", np.zeros((4, 4, 3)))
