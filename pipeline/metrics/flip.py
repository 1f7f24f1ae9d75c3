"""HDR-FLIP (NVIDIA's perceptual difference, package flip-evaluator) on linear Rec.709 images.
flip_evaluator.evaluate(reference, test, "HDR") returns (error map (H, W, 1), mean, parameters);
HDR mode tone-maps over a range of exposures it picks from the reference, at 67 pixels/degree."""

from __future__ import annotations

import hashlib
import os
import threading
from collections import OrderedDict

import numpy as np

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
_maps: OrderedDict[bytes, tuple[np.ndarray, float]] = OrderedDict()


_lock = threading.Lock()  # the batch scores in threads (pipeline/batch/evaluate.py)


def flip_map(image: np.ndarray, reference: np.ndarray) -> tuple[np.ndarray, float]:
    ref, img = _prepare(reference), _prepare(image)
    key = hashlib.blake2b(ref.tobytes() + img.tobytes() + repr(ref.shape).encode(), digest_size=20).digest()
    with _lock:
        if key in _maps:
            _maps.move_to_end(key)
            return _maps[key]
    error, mean, _ = flip_evaluator.evaluate(ref, img, "HDR", applyMagma=False)
    entry = (np.asarray(error)[..., 0], float(mean))
    with _lock:
        _maps[key] = entry
        while sum(m.nbytes for m, _ in _maps.values()) > CACHE_BYTES and len(_maps) > 1:
            _maps.popitem(last=False)
    return entry


def flip(image: np.ndarray, reference: np.ndarray) -> float:
    return flip_map(image, reference)[1]
