"""pyvista previews of each scene's geometry, camera and lights. A failed preview is a line
saying why, never a failed report."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

TIMEOUT_S = 90
ROOT = Path(__file__).resolve().parents[2]


def preview(scene_path: str, out: Path) -> str | None:
    """None on success, else the reason."""
    if not scene_path or not Path(scene_path).is_file():
        return f"scene file {scene_path!r} not found"
    env = dict(
        os.environ,
        VTK_DEFAULT_OPENGL_WINDOW=os.environ.get("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow"),
        PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
    )
    try:
        r = subprocess.run(
            [sys.executable, "-m", "reports.sections.preview_render", scene_path, str(out)],
            capture_output=True,
            text=True,
            timeout=TIMEOUT_S,
            env=env,
            cwd=ROOT,
        )
    except subprocess.TimeoutExpired:
        return f"pyvista did not finish within {TIMEOUT_S} s"
    if r.returncode != 0 or not out.is_file():
        lines = (r.stderr or r.stdout).strip().splitlines()
        ours = [line.removeprefix("preview: ") for line in lines if line.startswith("preview: ")]
        # VTK's first complaint about its window is the cause; what follows is the fallout.
        window = [line for line in lines if "Failed to create" in line or "EGL" in line]
        how = f" (killed by signal {-r.returncode})" if r.returncode < 0 else ""
        return f"pyvista rendering failed{how}: {(ours or window[:1] or lines[-1:] or [f'exit status {r.returncode}'])[-1]}"
    return None


def build(ctx) -> dict:
    items = []
    for row in ctx.scenes.itertuples() if not ctx.scenes.empty else []:
        path, url = ctx.path("images", f"preview_{row.name}.png")
        why = preview(row.path, path)
        items.append({"scene": row.name, "url": None if why else url, "why": why})
    return {"previews": items}
