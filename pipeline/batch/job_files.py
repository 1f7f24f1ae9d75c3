"""A job's output folder on disk: rendered into a private temporary folder beside its final one,
checked, recorded (every file's size, every frame's pixel hash) and moved into place whole, so
no reader (a rerun, a second run on the same folder, the scorer) ever sees half a job; and
verified against that record before it is reused, so a damaged cache is rendered again instead
of trusted.

The record is the job's marker, OUT/jobs/<key>/job.json: {"key", "status": "ok", "files":
{name: {"bytes": size}}, "pixel_sha256": [one per frame, manifest.pixel_hash], "aux_sha256":
[one per frame, channels_hash: the channels beside RGB]}. The pixel hash is the manifest's (RGB
only, what `visreuse reproduce` compares); the scoring also reads the aux channels (aux.M), so
they are hashed too: damage there is found as well (uncompressed frames keep aux.vbar last in
the file, where a torn write lands). A marker without aux_sha256 (an older one) is verified on
RGB alone.

Recording and verifying decode every frame to hash its pixels (~2.5 ms a 320x180 frame), a
job's frames in two threads (OpenImageIO's read and hashlib release the GIL: 1.3-1.45x); both
hand the frames they decoded back (core.exr.Frame), so the batch scores them without decoding
the same files again."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import uuid
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from core.exr import Frame, read_exr
from renderers.base import RenderResult

from .manifest import pixel_hash

MARKER = "job.json"
STAGING = ".staging-"  # OUT/jobs/.staging-<key16>-<pid>-<random>: a job being rendered
RETIRED = ".retired-"  # a damaged folder on its way out
_FRAME_THREADS = ThreadPoolExecutor(2, thread_name_prefix="frames")


def staging_folder(final: str | Path) -> Path:
    final = Path(final)
    return final.parent / f"{STAGING}{final.name}-{os.getpid()}-{uuid.uuid4().hex[:8]}"


def channels_hash(frame: Frame) -> str:
    """sha256 of a frame's channels beside RGB (var.R, var.G, var.B as `var`, and aux.*): each
    plane's manifest.pixel_hash (its encoding: shape, little-endian float32) under its name, in
    name order."""
    planes = {f"aux.{k}": v for k, v in frame.aux.items()}
    if frame.var is not None:
        planes["var"] = frame.var
    listing = "".join(f"{name}\t{pixel_hash(planes[name])}\n" for name in sorted(planes))
    return hashlib.sha256(listing.encode()).hexdigest()


def _read_hashed(path: Path) -> tuple[Frame, str, str]:
    frame = read_exr(path)
    return frame, pixel_hash(frame.rgb), channels_hash(frame)


def _frames_hashed(paths: list[Path]) -> tuple[list[Frame], list[str], list[str]]:
    """The frames decoded, their RGB pixel hashes and their other channels' hashes, in order."""
    read = list(_FRAME_THREADS.map(_read_hashed, paths))
    return [r[0] for r in read], [r[1] for r in read], [r[2] for r in read]


def record(folder: str | Path, key: str) -> tuple[dict, list[Frame]]:
    """Write the marker of a finished render in `folder`; returns it and the frames read back to
    hash them. Raises when a frame the render lists is missing or unreadable."""
    folder = Path(folder)
    result = RenderResult.load(folder)
    missing = [f.name for f in result.frames if not f.is_file()]
    if missing:
        raise RuntimeError(f"render reported frames it did not write: {', '.join(missing)}")
    files = {p.name: {"bytes": p.stat().st_size} for p in sorted(folder.iterdir()) if p.is_file() and p.name != MARKER}
    frames, rgb_hashes, aux_hashes = _frames_hashed(result.frames)
    marker = {"key": key, "status": "ok", "files": files, "pixel_sha256": rgb_hashes, "aux_sha256": aux_hashes}
    (folder / MARKER).write_text(json.dumps(marker, indent=1))
    return marker, frames


def install(staged: str | Path, final: str | Path) -> None:
    """Move a recorded job folder into its final place (whatever was there goes)."""
    staged, final = Path(staged), Path(final)
    if final.exists():
        retired = final.parent / f"{RETIRED}{final.name}-{uuid.uuid4().hex[:8]}"
        os.replace(final, retired)
        shutil.rmtree(retired, ignore_errors=True)
    os.replace(staged, final)


def verify(folder: str | Path, key: str, pixels: bool = True) -> str | None:
    """None when `folder` holds a finished render of job `key` whose files match their record,
    else what is wrong (missing, damaged, another job's). pixels=False checks sizes only."""
    return verified(folder, key, pixels)[0]


def verified(
    folder: str | Path, key: str, pixels: bool = True
) -> tuple[str | None, RenderResult | None, list[Frame] | None]:
    """verify's answer, with the render (render.json) and, where pixels were checked and match,
    the frames read back to hash them."""
    folder = Path(folder)
    try:
        marker = json.loads((folder / MARKER).read_text())
        result = RenderResult.load(folder)
    except (OSError, ValueError, KeyError) as e:
        return f"no finished render ({type(e).__name__})", None, None
    problem = _mismatch(folder, key, marker, result)
    if problem or not pixels:
        return problem, result, None
    try:
        frames, rgb_hashes, aux_hashes = _frames_hashed(result.frames)
    except Exception as e:  # noqa: BLE001 - an unreadable frame is a damaged one
        return f"a frame does not read back ({type(e).__name__}: {e})", result, None
    if rgb_hashes != marker.get("pixel_sha256"):
        return "pixels differ from those rendered", result, None
    if "aux_sha256" in marker and aux_hashes != marker["aux_sha256"]:
        return "channels beside RGB (aux, var) differ from those rendered", result, None
    return None, result, frames


def _mismatch(folder: Path, key: str, marker: dict, result: RenderResult) -> str | None:
    """What the marker and the files' sizes say is wrong, or None."""
    if marker.get("key") != key or marker.get("status") != "ok":
        return "marker of another job"
    if len(result.record.get("timings", [])) != len(result.frames):
        return "render.json lists frames without timings"
    files = marker.get("files")
    if not isinstance(files, dict):
        return "marker without file sizes (written by an older visreuse)"
    for name in [f.name for f in result.frames] + ["render.json"]:
        if name not in files:
            return f"{name} not in the marker"
    for name, entry in files.items():
        try:
            size = (folder / name).stat().st_size
        except OSError:
            return f"{name} missing"
        if size != entry.get("bytes"):
            return f"{name} is {size} bytes, {entry.get('bytes')} when rendered"
    return None


def clean_stale(jobs_root: str | Path) -> int:
    """Remove staging and retired folders a killed run left; call only while holding the results
    folder's lock (no other run's staging folder can be live then). Returns how many."""
    root = Path(jobs_root)
    if not root.is_dir():
        return 0
    stale = [p for p in root.iterdir() if p.name.startswith((STAGING, RETIRED))]
    for p in stale:
        shutil.rmtree(p, ignore_errors=True)
    return len(stale)
