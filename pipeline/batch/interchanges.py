"""The batch's scene interchanges: each (scene, resolution) is loaded from USD and written once
per results folder, content-addressed, as OUT/scenes/<scene_hash>/ (scene.json + scene.bin, the
folder moved into place whole, so a reader never sees half of one), and shared by every job of
that scene through Job.interchange. OUT/scenes/by-source/<source hash>-<W>x<H> names the folder a
scene gives at a resolution, so a later batch finds it without parsing the USD stage again (the
source hash is the scene's IR hash: it changes with any layer the stage composes)."""

from __future__ import annotations

import json
import os
import shutil
import uuid
from pathlib import Path

from core import interchange

ALIASES = "by-source"


def _valid(folder: Path) -> bool:
    """A complete interchange folder: its header reads and scene.bin holds every buffer."""
    try:
        header = interchange.read_header(folder)
        size = (folder / "scene.bin").stat().st_size
    except (OSError, interchange.InterchangeError):
        return False
    ends = [b["offset"] + b["nbytes"] for b in header.get("buffers", {}).values()]
    return header.get("scene_hash") == folder.name and size >= max(ends, default=0)


def _alias(root: Path, source_hash: str, resolution) -> Path:
    w, h = resolution
    return root / ALIASES / f"{source_hash}-{int(w)}x{int(h)}"


def _write_atomically(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex}")
    tmp.write_text(text)
    os.replace(tmp, path)


def ensure(root: str | Path, scene_path: str, resolution, source_hash: str | None = None) -> Path:
    """The interchange folder of `scene_path` at `resolution` under `root` (OUT/scenes), written
    if it is not there yet."""
    root = Path(root)
    if source_hash:
        try:
            known = root / _alias(root, source_hash, resolution).read_text().strip()
            if _valid(known):
                return known
        except OSError:
            pass
    from pipeline.usd.loader import load_scene  # only when the folder is not there yet

    scene = load_scene(scene_path, resolution=tuple(resolution) if resolution else None)
    header, blob = interchange.scene_to_header(scene)
    final = root / header["scene_hash"]
    if not _valid(final):
        root.mkdir(parents=True, exist_ok=True)
        tmp = root / f".tmp-{os.getpid()}-{uuid.uuid4().hex[:8]}"
        tmp.mkdir()
        try:
            (tmp / "scene.bin").write_bytes(blob)
            (tmp / "scene.json").write_text(json.dumps(header, indent=1))
            if final.exists():  # a damaged one: set it aside, then move the new one in
                shutil.rmtree(final, ignore_errors=True)
            try:
                os.replace(tmp, final)
            except OSError:  # another writer put the same content there first
                if not _valid(final):
                    raise
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    if source_hash:
        _write_atomically(_alias(root, source_hash, resolution), final.name)
    return final
