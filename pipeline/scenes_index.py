"""The bundled scenes (scenes/usd/*.usda) and resolving a scene id or path to a file."""

from __future__ import annotations

from pathlib import Path

SCENES_DIR = Path(__file__).resolve().parent.parent / "scenes" / "usd"


def bundled() -> list[Path]:
    return sorted(SCENES_DIR.glob("*.usda"))


def resolve(name_or_path: str | Path) -> Path:
    """A bundled scene id ("cornell") or a path to a USD file -> its Path. FileNotFoundError if neither."""
    path = Path(name_or_path)
    if path.suffix and path.exists():
        return path
    candidate = SCENES_DIR / f"{name_or_path}.usda"
    if candidate.is_file():
        return candidate
    if path.exists():
        return path
    ids = ", ".join(p.stem for p in bundled()) or "none"
    raise FileNotFoundError(f"{name_or_path}: neither a file nor a bundled scene (bundled: {ids})")
