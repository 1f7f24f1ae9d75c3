"""A method job's chosen frames denoised and scored like its raw frames, under `denoised.<metric>`
names: per frame, and for the whole job (frame NULL) the mean over the denoised frames, with
`denoised.frames` (how many), `denoised.cached` (the share read from the cache) and
`denoised.ms` (the time spent denoising them now: 0 for a reused job). The reference is never
denoised: a denoised frame is scored against the same reference as the raw one."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from core.exr import Frame, ImageReadError

from . import cache
from .oidn_filter import DenoiserError, DenoiserUnavailable
from .settings import DenoiseSettings

PREFIX = "denoised."
Row = tuple[dict[str, float], "int | None"]


def denoised_rows(
    job_out: str, frames: list[Frame], settings: DenoiseSettings, metrics: Callable[[np.ndarray, int], dict]
) -> tuple[list[Row], str | None]:
    """(rows, the error that stopped the denoising or None). metrics(image, frame index): the
    raw scoring's values of an image as frame f (its reference frame, FLIP where the raw frame
    gets it)."""
    chosen = settings.chosen(len(frames))
    folder = cache.folder_for(job_out)
    rows: list[Row] = []
    whole: dict[str, list[float]] = {}
    cached, ms = 0, 0.0
    try:
        for f in chosen:
            d = cache.denoised_frame(frames[f], folder)
            cached += int(d.cached)
            ms += d.ms
            values = {PREFIX + k: v for k, v in metrics(d.rgb, f).items()}
            rows.append((values, f))
            for k, v in values.items():
                whole.setdefault(k, []).append(v)
    except (ImageReadError, DenoiserError, DenoiserUnavailable, OSError) as e:
        return [({PREFIX + "failed": 1.0}, None)], f"{type(e).__name__}: {e}"
    summary = {k: float(np.mean(v)) for k, v in whole.items()}
    summary |= {PREFIX + "frames": float(len(chosen)), PREFIX + "cached": cached / max(1, len(chosen))}
    summary[PREFIX + "ms"] = ms
    rows.append((summary, None))
    return rows, None
