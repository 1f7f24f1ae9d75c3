"""Denoised frames on disk, content-addressed like renders: OUT/denoised/<key>.exr beside
OUT/jobs/, the key a hash of the denoiser's version, its guides and the exact float32 pixels it
reads (colour, albedo, normal). A reused job's frames are the same pixels, so they are read back,
never denoised again; a changed frame has another key and is denoised afresh. Written to a
temporary name and moved into place, so a reader never sees half a file. Each use marks the file
(its mtime), so `visreuse prune` removes the ones no kept run used (remove_unused)."""

from __future__ import annotations

import hashlib
import os
import time
import uuid
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from core.exr import Frame, ImageReadError, read_exr, write_exr

from . import oidn_filter

DENOISED = "denoised"


def folder_for(job_out: str | Path) -> Path:
    """The denoised frames' folder of the results folder a job's output lies in (OUT/jobs/<key>)."""
    return Path(job_out).parent.parent / DENOISED


@dataclass
class Denoised:
    rgb: np.ndarray  # (H, W, 3) float32
    path: Path
    cached: bool  # read back, not denoised now
    ms: float  # spent denoising (0 when cached)


def guides(frame: Frame) -> tuple[np.ndarray, np.ndarray]:
    albedo, normal = frame.albedo, frame.normal
    if albedo is None or normal is None:
        raise ImageReadError(
            "the frame has no aux.albedo / aux.normal channels, the denoiser's guides "
            '(docs/interchange.md "Render output"): render it again with this version\'s backends'
        )
    return albedo, normal


def frame_key(frame: Frame, guided: bool = True) -> str:
    h = hashlib.sha256(f"{oidn_filter.version()}|guided={guided}|{frame.rgb.shape}".encode())
    planes = [frame.rgb, *guides(frame)] if guided else [frame.rgb]
    for a in planes:
        h.update(np.ascontiguousarray(a, dtype=np.float32).tobytes())
    return h.hexdigest()


def denoised_frame(frame: Frame, folder: str | Path, guided: bool = True) -> Denoised:
    """The frame denoised (guided: with its albedo and normal), from the cache where it is there."""
    folder = Path(folder)
    path = folder / f"{frame_key(frame, guided)}.exr"
    if path.exists():
        try:
            rgb = read_exr(path).rgb
            os.utime(path)  # used now: `visreuse prune` keeps what the kept runs used (remove_unused)
            return Denoised(rgb, path, True, 0.0)
        except (ImageReadError, OSError):
            pass  # a damaged file: denoised again and replaced
    t0 = time.perf_counter()
    rgb = oidn_filter.denoise(frame.rgb, *(guides(frame) if guided else (None, None)))
    ms = 1e3 * (time.perf_counter() - t0)
    folder.mkdir(parents=True, exist_ok=True)
    tmp = folder / f".{path.stem[:16]}-{os.getpid()}-{uuid.uuid4().hex[:8]}.tmp.exr"
    write_exr(tmp, rgb, attributes={"denoiser": oidn_filter.version(), "guided": str(guided)})
    os.replace(tmp, path)
    return Denoised(rgb, path, False, ms)


def remove_unused(folder: str | Path, before: float, dry_run: bool = False) -> tuple[int, int]:
    """Remove (dry_run: only count) the denoised frames not written or read since `before` (a
    POSIX time: the start of the oldest run `visreuse prune` keeps): (files, bytes)."""
    count = size = 0
    for path in Path(folder).glob("*.exr"):
        st = path.stat()
        if st.st_mtime < before:
            count, size = count + 1, size + st.st_size
            if not dry_run:
                path.unlink()
    return count, size
