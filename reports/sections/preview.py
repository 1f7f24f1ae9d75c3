"""pyvista previews of each scene from outside (geometry in its materials' colours, the lights as
their shapes, the camera frustum) beside the camera's view: every scene in one subprocess
(preview_render). A failed preview is a line saying why, never a failed report."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

TIMEOUT_S = 60  # start-up (imports, GL context) ...
TIMEOUT_PER_SCENE_S = 15  # ... plus this per scene
ROOT = Path(__file__).resolve().parents[2]


def _crash_reason(r: subprocess.CompletedProcess) -> str:
    lines = (r.stderr or r.stdout).strip().splitlines()
    ours = [line.removeprefix("preview: ") for line in lines if line.startswith("preview: ")]
    # VTK's first complaint about its window is the cause; what follows is the fallout.
    window = [line for line in lines if "Failed to create" in line or "EGL" in line]
    how = f" (killed by signal {-r.returncode})" if r.returncode < 0 else ""
    return f"pyvista rendering failed{how}: {(ours or window[:1] or lines[-1:] or [f'exit status {r.returncode}'])[-1]}"


def preview_all(items: list[tuple[str, Path]]) -> list[str | None]:
    """[(scene file, PNG to write)] -> per item None on success, else the reason."""
    why: list[str | None] = [
        None if path and Path(path).is_file() else f"scene file {path!r} not found" for path, _ in items
    ]
    pending = [i for i, w in enumerate(why) if w is None]
    todo = [(str(items[i][0]), str(items[i][1])) for i in pending]
    if not todo:
        return why
    env = dict(
        os.environ,
        VTK_DEFAULT_OPENGL_WINDOW=os.environ.get("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow"),
        PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
    )
    timeout = TIMEOUT_S + TIMEOUT_PER_SCENE_S * len(todo)
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
        json.dump([{"scene": s, "out": o} for s, o in todo], f)
    try:
        r = subprocess.run(
            [sys.executable, "-m", "reports.sections.preview_render", f.name],
            capture_output=True,
            text=True,
            timeout=timeout,
            env=env,
            cwd=ROOT,
        )
        failed = {}
        for line in r.stdout.splitlines():
            if line.startswith("preview-failed: "):
                out, _, reason = line.removeprefix("preview-failed: ").partition(": ")
                failed[out] = f"pyvista rendering failed: {reason}"
        crash = None if r.returncode == 0 else _crash_reason(r)
    except subprocess.TimeoutExpired:
        failed, crash = {}, f"pyvista did not finish within {timeout} s"
    finally:
        os.unlink(f.name)
    for i, (_, out) in zip(pending, todo):
        ok = Path(out).is_file() and Path(out).stat().st_size > 0
        why[i] = failed.get(out) or (None if ok else crash or f"pyvista wrote no image to {out}")
    return why


def preview(scene_path: str, out: Path) -> str | None:
    """One scene: None on success, else the reason."""
    return preview_all([(scene_path, out)])[0]


def build(ctx) -> dict:
    rows = list(ctx.scenes.itertuples()) if not ctx.scenes.empty else []
    targets = [ctx.path("images", f"preview_{row.name}.png") for row in rows]
    for path, _ in targets:  # a stale image from an earlier build must not pass for this one
        path.unlink(missing_ok=True)
    reasons = preview_all([(row.path, path) for row, (path, _) in zip(rows, targets)])
    return {
        "previews": [
            {"scene": row.name, "url": None if why else url, "why": why}
            for row, (_, url), why in zip(rows, targets, reasons)
        ]
    }
