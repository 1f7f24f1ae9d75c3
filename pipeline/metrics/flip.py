"""HDR-FLIP (NVIDIA's perceptual difference, package flip-evaluator) on linear Rec.709 images.
flip_evaluator.evaluate(reference, test, "HDR") returns (error map (H, W, 1), mean, parameters);
HDR mode tone-maps over a range of exposures it picks from the reference, at 67 pixels/degree."""

from __future__ import annotations

import os

import numpy as np

from .kept import Kept, pixels_key

# flip-evaluator's own libgomp spins its threads at every barrier by default; on a machine whose
# cores are busy (a batch renders beside the scoring) that spinning made a 96x54 map 3-7x slower
# (bench/README.md). Its libgomp reads the policy once, when it loads: set it for the import only,
# so the renderers this process starts later keep their own environment.
_given = os.environ.get("OMP_WAIT_POLICY")
os.environ["OMP_WAIT_POLICY"] = _given or "PASSIVE"
import flip_evaluator  # noqa: E402

if _given is None:
    del os.environ["OMP_WAIT_POLICY"]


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

    def evaluate() -> tuple[np.ndarray, float]:
        error, mean, _ = flip_evaluator.evaluate(ref, img, "HDR", applyMagma=False)
        return np.asarray(error)[..., 0], float(mean)

    return _maps.get(pixels_key(ref, img), evaluate)


def flip(image: np.ndarray, reference: np.ndarray) -> float:
    return flip_map(image, reference)[1]
