"""HDR-FLIP (NVIDIA's perceptual difference, package flip-evaluator) on linear Rec.709 images.
flip_evaluator.evaluate(reference, test, "HDR") returns (error map (H, W, 1), mean, parameters);
HDR mode tone-maps over a range of exposures it picks from the reference, at 67 pixels/degree."""

from __future__ import annotations

import flip_evaluator
import numpy as np


def _prepare(x: np.ndarray) -> np.ndarray:
    # FLIP wants nonnegative HxWx3 float32; NaN/Inf (a broken render) become 0 rather than crash.
    x = np.nan_to_num(np.asarray(x, np.float32), nan=0.0, posinf=0.0, neginf=0.0)
    return np.ascontiguousarray(np.clip(x, 0, None))


def flip_map(image: np.ndarray, reference: np.ndarray) -> tuple[np.ndarray, float]:
    error, mean, _ = flip_evaluator.evaluate(_prepare(reference), _prepare(image), "HDR", applyMagma=False)
    return np.asarray(error)[..., 0], float(mean)


def flip(image: np.ndarray, reference: np.ndarray) -> float:
    return flip_map(image, reference)[1]
