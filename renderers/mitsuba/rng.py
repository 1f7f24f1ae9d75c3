"""pcg4d counter-based random numbers in Dr.Jit UInt32 arithmetic, word for word as
renderers/embree/src/rng.h: draw i of (pixel, frame, seed, stream) is word i % 4 of
pcg4d(pixel, frame, seed, stream << 24 | i // 4). The same seed gives the same numbers as the
Embree backend (and every other backend that follows rng.h)."""

from __future__ import annotations

from .env import load

mi, dr, _variant, _ = load()

STREAM = {"initial": 1, "temporal": 2, "spatial": 3, "schedule": 4, "reference": 5, "vpl": 6, "rawbench": 7}
STREAM_SHIFT = 24
_A, _C = 1664525, 1013904223


def pcg4d(v0, v1, v2, v3):
    U = mi.UInt32
    v0, v1, v2, v3 = (U(v) * U(_A) + U(_C) for v in (v0, v1, v2, v3))
    v0 = v0 + v1 * v3
    v1 = v1 + v2 * v0
    v2 = v2 + v0 * v1
    v3 = v3 + v1 * v2
    v0, v1, v2, v3 = (v ^ (v >> 16) for v in (v0, v1, v2, v3))
    v0 = v0 + v1 * v3
    v1 = v1 + v2 * v0
    v2 = v2 + v0 * v1
    v3 = v3 + v1 * v2
    return v0, v1, v2, v3


def to_unit_float(u):
    """24 mantissa bits in [0, 1), never 1.0 (rng.h Rng::next)."""
    return mi.Float(u >> 8) * (1.0 / 16777216.0)


class Rng:
    """Per-lane stream. `index` is the draw counter: a Python int while every lane draws in step
    (then one hash serves four draws), or a UInt32 array once lanes draw different counts."""

    def __init__(self, seed: int, frame: int, pixel, stream: str):
        self.seed, self.frame, self.pixel = int(seed), int(frame), pixel
        self.base = STREAM[stream] << STREAM_SHIFT
        self.index = 0
        self._block, self._words, self._fs = None, None, None

    def _hash(self, block):
        # frame and seed are opaque (kernel parameters, not literals): one compiled kernel serves
        # every frame and seed instead of a JIT compile per frame
        if self._fs is None:
            self._fs = (dr.opaque(mi.UInt32, self.frame), dr.opaque(mi.UInt32, self.seed))
        return pcg4d(self.pixel, self._fs[0], self._fs[1], mi.UInt32(self.base) + block)

    def next_u32(self, active=None):
        if isinstance(self.index, int) and active is None:
            block, word = self.index >> 2, self.index & 3
            if self._block != block:
                self._words, self._block = self._hash(mi.UInt32(block)), block
            self.index += 1
            return self._words[word]
        index = mi.UInt32(self.index) if isinstance(self.index, int) else self.index
        w = self._hash(index >> 2)
        word = index & 3
        out = dr.select(word == 0, w[0], dr.select(word == 1, w[1], dr.select(word == 2, w[2], w[3])))
        self.index = index + 1 if active is None else dr.select(active, index + 1, index)
        return out

    def next(self, active=None):
        return to_unit_float(self.next_u32(active))
