"""A job's scene as the backends read it: the USD stage loaded once into a content-addressed
interchange folder (pipeline/batch/interchanges.py) and attached to the job, so no backend
parses USD. The batch attaches OUT/scenes/<hash>; a single render, a test or a benchmark
attaches the user's cache folder ($VISREUSE_CACHE, else $XDG_CACHE_HOME/visreuse, else
~/.cache/visreuse), shared by every later job of the same scene and resolution."""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

from renderers.base import Job

from .batch import interchanges


def cache_root() -> Path:
    if os.environ.get("VISREUSE_CACHE"):
        return Path(os.environ["VISREUSE_CACHE"]) / "scenes"
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "visreuse" / "scenes"


# (stage path, its size and mtime, resolution, root) -> folder: a process renders many jobs of one
# stage (tests, benchmarks); the stage is parsed once, not once a job.
_known: dict[tuple, Path] = {}


def attach_interchange(job: Job, root: str | Path | None = None) -> Job:
    """`job` with its scene's interchange folder (written under `root` if not there yet); a job
    that has one already is returned as it is."""
    if job.interchange:
        return job
    root = Path(root) if root else cache_root()
    try:
        st = os.stat(job.scene)
        key: tuple | None = (os.path.abspath(job.scene), st.st_size, st.st_mtime_ns, job.resolution, str(root))
    except OSError:
        key = None  # a bundled scene's id: interchanges.ensure resolves it (or names the problem)
    folder = _known.get(key) if key else None
    if folder is None or not (folder / "scene.json").is_file():
        folder = interchanges.ensure(root, job.scene, job.resolution)
        if key:
            _known[key] = folder
    return dataclasses.replace(job, interchange=str(folder))
