"""The last values computed, kept for reuse: what the scoring computes again and again for the
same input (a reference's frames, its ICtCp, a FLIP map the report draws after the batch scored
it). A least-recently-used table bounded by a count or by bytes; thread-safe, for the batch
scores in threads (pipeline/batch/evaluate.py): two threads missing one key both compute it,
never a wrong value."""

from __future__ import annotations

import hashlib
import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Any

import numpy as np


class Kept:
    def __init__(
        self, items: int | None = None, max_bytes: int | None = None, nbytes: Callable[[Any], int] | None = None
    ):
        """items: at most this many values; max_bytes: at most this many bytes by nbytes(value)
        (the newest value is kept even when it alone is larger)."""
        self.items, self.max_bytes, self.nbytes = items, max_bytes, nbytes
        self._values: OrderedDict[Hashable, Any] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, key: Hashable, compute: Callable[[], Any]) -> Any:
        with self._lock:
            if key in self._values:
                self._values.move_to_end(key)
                return self._values[key]
        value = compute()
        with self._lock:
            self._values[key] = value
            while len(self._values) > 1 and self._over():
                self._values.popitem(last=False)
        return value

    def _over(self) -> bool:
        if self.items is not None and len(self._values) > self.items:
            return True
        if self.max_bytes is not None and self.nbytes is not None:
            return sum(self.nbytes(v) for v in self._values.values()) > self.max_bytes
        return False


def pixels_key(*arrays: np.ndarray) -> bytes:
    """A key for values computed from these arrays: a digest of their pixels and shapes."""
    h = hashlib.blake2b(digest_size=20)
    for a in arrays:
        h.update(np.ascontiguousarray(a).tobytes())
        h.update(repr(a.shape).encode())
    return h.digest()
