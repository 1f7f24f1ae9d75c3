"""Remove the renders of a results folder that no recent run refers to (`visreuse prune`).

Every change of a backend's sources changes its version and with it every job key
(pipeline/batch/jobs.py), so the next run renders every job again into new folders, and the old
ones stay: a nightly results folder grows by the whole batch (~3 GB at the default spec) each
time the renderers change. The store keeps every run's metrics; the frames are what takes the
space.

What goes: a job folder that a run of this store rendered or reused, unless one of the latest
`keep_runs` runs (any spec, finished or killed: a killed run's jobs are what its rerun resumes
from) refers to it. A folder this store does not know (another store's, a user's) is never
touched, only counted. The staging and retired folders a killed run left go too
(job_files.clean_stale). The whole of it holds the results folder's lock, so it never removes a
folder that a run is writing or about to reuse. Denoised frames (OUT/denoised/, keyed by content,
not by job) go where none of the kept runs used them: not written or read since the oldest kept
run started (pipeline/denoise/cache.py)."""

from __future__ import annotations

import shutil
import sqlite3
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path

from pipeline.denoise.cache import DENOISED, remove_unused

from . import job_files
from .lock import results_lock


class PruneError(ValueError):
    """An impossible request (keep_runs < 1, no store)."""


@dataclass
class Pruned:
    kept_runs: list[int]
    removed: list[Path] = field(default_factory=list)  # job folders removed (or, dry run, to remove)
    bytes: int = 0  # their size on disk
    kept: int = 0  # job folders the kept runs refer to, on disk
    unknown: int = 0  # job folders the store does not know: left alone
    stale: int = 0  # staging / retired folders of killed runs removed
    denoised: int = 0  # denoised frames (OUT/denoised/) no kept run used, removed
    denoised_bytes: int = 0


def _size(folder: Path) -> int:
    return sum(p.stat().st_size for p in folder.rglob("*") if p.is_file())


def _job_roots(out_root: Path) -> list[Path]:
    """OUT/jobs and each `visreuse nightly --fresh` folder's OUT/fresh/<time>/jobs."""
    fresh = sorted(p / "jobs" for p in (out_root / "fresh").glob("*") if (p / "jobs").is_dir())
    return [r for r in [out_root / "jobs", *fresh] if r.is_dir()]


def _job_outs(store_path: Path) -> tuple[list[int], dict[int, set[Path]], dict[int, float]]:
    """The store's run ids, newest first, each run's job folders (resolved) and its start (POSIX)."""
    if not store_path.is_file():
        raise PruneError(f"no results store at {store_path}")
    try:
        with sqlite3.connect(f"file:{store_path}?mode=ro", uri=True) as conn:
            rows = list(conn.execute("SELECT id, started FROM runs ORDER BY id DESC"))
            runs = [r[0] for r in rows]
            started = {r: datetime.fromisoformat(t).timestamp() for r, t in rows if t}
            outs: dict[int, set[Path]] = {r: set() for r in runs}
            for run_id, out in conn.execute("SELECT run_id, out FROM jobs WHERE out IS NOT NULL"):
                outs.setdefault(run_id, set()).add(Path(out).resolve())
    except sqlite3.Error as e:
        raise PruneError(f"results store {store_path} unreadable: {e}") from e
    return runs, outs, started


def prune(store_path: str | Path, out_root: str | Path, keep_runs: int = 1, dry_run: bool = False) -> Pruned:
    """Remove (dry_run: only list) the job folders under out_root that no run among the store's
    latest keep_runs refers to. Raises PruneError on an impossible request and
    lock.ResultsFolderBusy while a run holds the folder."""
    if keep_runs < 1:
        raise PruneError(f"keep_runs {keep_runs}: at least the latest run is kept (expected an integer >= 1)")
    store_path, out_root = Path(store_path), Path(out_root)
    runs, outs, started = _job_outs(store_path)
    result = Pruned(kept_runs=runs[:keep_runs])
    kept = set().union(*(outs[r] for r in result.kept_runs))
    known = set().union(*outs.values())
    with results_lock(out_root, wait=False):
        for root in _job_roots(out_root):
            if not dry_run:
                result.stale += job_files.clean_stale(root)
            for folder in sorted(p for p in root.iterdir() if p.is_dir()):
                if folder.name.startswith((job_files.STAGING, job_files.RETIRED)):
                    continue
                where = folder.resolve()
                if where in kept:
                    result.kept += 1
                elif where not in known:
                    result.unknown += 1
                else:
                    result.bytes += _size(folder)
                    result.removed.append(folder)
                    if not dry_run:
                        shutil.rmtree(folder)
            if not dry_run and root.parent.parent.name == "fresh" and not any(root.iterdir()):
                shutil.rmtree(root.parent)  # a nightly --fresh folder with nothing left in it
        kept_starts = [started[r] for r in result.kept_runs if r in started]
        if kept_starts:  # denoised frames are content-addressed: kept by use, not by job
            result.denoised, result.denoised_bytes = remove_unused(out_root / DENOISED, min(kept_starts), dry_run)
    return result
