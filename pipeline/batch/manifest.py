"""The reproducibility manifest of a batch run: everything `visreuse reproduce` needs to render
every job again and to tell whether it got the same images.

Written by run_batch as OUT/reports/run-<id>/manifest.json (beside the report; its path is in
the store's runs.manifest). Pixel hashes are of the float32 RGB arrays read back with
read_exr, not of the EXR files: the header carries metadata (the job, its output folder,
the git revision) that changes while the pixels do not.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from core import provenance
from core.exr import read_exr

FORMAT = 1
NAME = "manifest.json"


def pixel_hash(rgb: np.ndarray) -> str:
    """sha256 of an image's RGB as little-endian float32, its shape first (a 2x8 image must not
    hash like a 4x4 one)."""
    data = np.ascontiguousarray(rgb, dtype="<f4")
    h = hashlib.sha256(f"{data.shape}".encode())
    h.update(data.tobytes())
    return h.hexdigest()


def frame_hashes(frame_files) -> list[str]:
    return [pixel_hash(read_exr(f).rgb) for f in frame_files]


def file_sha256(path: str | Path) -> str | None:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return None


def _resolved_spec(spec) -> dict:
    d = {f.name: getattr(spec, f.name) for f in dataclasses.fields(spec) if f.name not in ("raw", "sweeps", "denoise")}
    d["sweeps"] = [dataclasses.asdict(s) for s in spec.sweeps]
    d["denoise"] = dataclasses.asdict(spec.denoise)
    return json.loads(json.dumps(d, default=list))


def job_entry(planned, outcome) -> dict:
    """One job: what it is (enough to render it again) and what it gave."""
    from renderers.base import RenderResult

    job = planned.job
    entry = {
        "key": planned.key,
        "scene": planned.scene.name,
        "scene_path": str(job.scene),
        "scene_hash": planned.scene.scene_hash,
        "backend": job.backend,
        "backend_version": planned.backend_version,
        "method": job.method,
        "params": job.params,
        "seed": job.seed,
        "frames": job.frames,
        "spp": job.spp,
        "resolution": list(job.resolution) if job.resolution else None,
        "reference_key": planned.reference_key,
        "status": outcome.status,
        "reason": outcome.reason,
        "cached": outcome.cached,
        "out": str(job.out),
        "frame_files": [],
        "pixel_sha256": [],
    }
    if outcome.status == "ok":
        result = RenderResult.load(job.out)
        entry["frame_files"] = [f.name for f in result.frames]
        entry["pixel_sha256"] = _recorded_hashes(job.out, len(result.frames)) or frame_hashes(result.frames)
    return entry


def _recorded_hashes(out, frames: int) -> list[str] | None:
    """The pixel hashes the job's marker recorded when it was rendered (and that its reuse
    verified), so the manifest does not read every frame again."""
    try:
        hashes = json.loads((Path(out) / "job.json").read_text()).get("pixel_sha256")
    except (OSError, ValueError, AttributeError):
        return None
    return hashes if isinstance(hashes, list) and len(hashes) == frames else None


def build(run_id: int, spec, outcomes: list, backend_versions: dict) -> dict:
    scenes: dict[str, dict] = {}
    for o in outcomes:
        info = o.planned.scene
        scenes.setdefault(
            info.name, {"path": info.path, "usda_sha256": file_sha256(info.path), "scene_hash": info.scene_hash}
        )
    return {
        "format": FORMAT,
        "run_id": run_id,
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "git_revision": provenance.git_revision(),
        "host": provenance.host(),
        "package_versions": provenance.package_versions(),
        "backend_versions": backend_versions,
        "spec": {"source": spec.source, "raw": spec.raw, "resolved": _resolved_spec(spec)},
        "seeds": {"methods": list(spec.seeds), "reference": spec.reference_seed},
        "scenes": scenes,
        "jobs": [job_entry(o.planned, o) for o in outcomes],
    }


def write(manifest: dict, folder: str | Path) -> Path:
    path = Path(folder) / NAME
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(manifest, indent=1, sort_keys=True, default=str))
    return path


def load(path: str | Path) -> dict:
    data = json.loads(Path(path).read_text())
    if data.get("format") != FORMAT:
        raise ValueError(f"{path}: manifest format {data.get('format')!r}, this visreuse reads {FORMAT}")
    return data
