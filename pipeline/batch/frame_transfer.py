"""A job's decoded frames (core.exr.Frame), handed from the worker process that recorded or
verified the job to the batch's scorer through one shared-memory block: pickled through the
outcome queue they cost ~20 ms of CPU a 320x180 job of 4 frames (pickle, pipe, unpickle), more
than half of decoding its EXRs again (~35 ms); a shared block costs a copy in and a copy out, of
what the scoring reads only.

A block is unlinked by the process that takes it; one never taken (its outcome lost with a
crashed worker) is unlinked by multiprocessing's resource tracker when the batch ends. Where a
block cannot be made or read (no room in /dev/shm), the frames are not handed over and the
scorer reads the files instead."""

from __future__ import annotations

import os
from dataclasses import dataclass
from multiprocessing import shared_memory

import numpy as np

from core.exr import ALBEDO, NORMAL, Frame

Layout = list[tuple[str, str, tuple[int, ...], str, int]]  # (field, aux name, shape, dtype, offset)


@dataclass
class SharedFrames:
    """What travels on the queue in the frames' place: the block's name and where each array is."""

    name: str
    frames: list[tuple[dict, Layout]]  # per frame: its attributes, its arrays


# The aux planes the scoring reads (evaluate: rays per shaded pixel from aux.M; the denoiser's
# guides, pipeline/denoise/): the others stay behind (a new block's pages cost as much to fault in
# as to copy).
SCORED_AUX = ("M", *ALBEDO, *NORMAL)


def _arrays(frame: Frame, aux: tuple[str, ...]) -> list[tuple[str, str, np.ndarray]]:
    out = [("rgb", "", frame.rgb)]
    if frame.var is not None:
        out.append(("var", "", frame.var))
    return out + [("aux", k, v) for k, v in frame.aux.items() if k in aux]


def _reserve(block: shared_memory.SharedMemory) -> None:
    """Allocate the block's pages now: a tmpfs file is only truncated to its size, and writing a
    page that a full /dev/shm cannot back kills the writer with SIGBUS instead of raising."""
    fd = getattr(block, "_fd", -1)  # POSIX only; where it is missing the copy takes its chance
    if fd >= 0:
        os.posix_fallocate(fd, 0, block.size)


def share(frames: list[Frame], aux: tuple[str, ...] = SCORED_AUX) -> SharedFrames | None:
    """Copy the frames' RGB, variance and `aux` planes into a new shared block (None where it
    cannot be made)."""
    arrays = [_arrays(f, aux) for f in frames]
    size = sum(a.nbytes for per_frame in arrays for _, _, a in per_frame)
    try:
        block = shared_memory.SharedMemory(create=True, size=max(size, 1))
    except OSError:
        return None
    try:
        _reserve(block)
    except OSError:  # /dev/shm is full (a container's is 64 MB by default)
        block.close()
        block.unlink()
        return None
    try:
        offset, layout = 0, []
        for frame, per_frame in zip(frames, arrays):
            places: Layout = []
            for field, key, a in per_frame:
                np.ndarray(a.shape, a.dtype, block.buf, offset)[...] = a
                places.append((field, key, a.shape, a.dtype.str, offset))
                offset += a.nbytes
            layout.append((frame.attributes, places))
        return SharedFrames(block.name, layout)
    except BaseException:
        block.unlink()
        raise
    finally:
        block.close()


def take(shared: SharedFrames) -> list[Frame] | None:
    """The frames, copied out of their block, which is then unlinked (None where it cannot be read)."""
    try:
        block = shared_memory.SharedMemory(name=shared.name)
    except OSError:
        return None
    try:
        frames = []
        for attributes, places in shared.frames:
            frame = Frame(rgb=np.empty(0), attributes=attributes)
            for field, key, shape, dtype, offset in places:
                a = np.ndarray(shape, np.dtype(dtype), block.buf, offset).copy()
                if field == "aux":
                    frame.aux[key] = a
                else:
                    setattr(frame, field, a)
            frames.append(frame)
        return frames
    finally:
        block.close()
        block.unlink()
