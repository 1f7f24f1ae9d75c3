"""HDR-FLIP (NVIDIA's perceptual difference, package flip-evaluator) on linear Rec.709 images.
flip_evaluator.evaluate(reference, test, "HDR") returns (error map (H, W, 1), mean, parameters);
HDR mode tone-maps over a range of exposures it picks from the reference, at 67 pixels/degree.
The maps are computed in processes of their own (flip_process: the library holds the GIL)."""

from __future__ import annotations

import numpy as np

from .flip_process import hdr_flip
from .kept import Kept, pixels_key


def _prepare(x: np.ndarray) -> np.ndarray:
    # FLIP wants nonnegative HxWx3 float32; NaN/Inf (a broken render) become 0 rather than crash.
    x = np.nan_to_num(np.asarray(x, np.float32), nan=0.0, posinf=0.0, neginf=0.0)
    return np.ascontiguousarray(np.clip(x, 0, None))


# HDR-FLIP tone-maps at every exposure the reference's range asks for (~1.5 s a 320x180 image at
# 23 exposures): a batch scores a job's FLIP and its report draws the same job's map, so the
# maps of the last images seen are kept (keyed by the pixels), up to CACHE_BYTES.
CACHE_BYTES = 256 << 20
_maps = Kept(max_bytes=CACHE_BYTES, nbytes=lambda entry: entry[0].nbytes)


def flip_map(image: np.ndarray, reference: np.ndarray) -> tuple[np.ndarray, float]:
    ref, img = _prepare(reference), _prepare(image)
    return _maps.get(pixels_key(ref, img), lambda: hdr_flip(ref, img))


def flip(image: np.ndarray, reference: np.ndarray) -> float:
    return flip_map(image, reference)[1]
