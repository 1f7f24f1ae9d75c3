"""Render pyvista off-screen previews of scenes: `python -m reports.sections.preview_render
JOBS.json`, JOBS a list of {"scene": USD path, "out": PNG path}. Every scene of a report in one
process: importing pyvista and USD and starting the GL context are most of a preview's cost.
preview.py runs this in a subprocess so a GL driver crash cannot take the report down.

Each image holds two views side by side: the scene from outside (behind and above the scene
camera, the walls between the viewer and the scene culled so a room shows its inside), with the
camera's frustum, the lights as their shapes and a dome as a sky shell (preview_geometry); and
the view from the scene camera. Per scene the script prints `preview-ok: OUT` or
`preview-failed: OUT: reason`; a failure before any scene prints `preview: reason` and exits 1."""

from __future__ import annotations

import ctypes.util
import json
import math
import os
import sys

os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")

import numpy as np  # noqa: E402

VIEW_W = 360  # pixels per view; the height follows the scene's aspect
BACKGROUND = "#202428"


def fail(cause: str) -> None:
    """The last stderr line is the cause preview.py shows; VTK's own lines come before it."""
    print(f"preview: {cause}", file=sys.stderr)
    sys.exit(1)


def _add(pv, plotter, shapes, outside: bool) -> None:
    """Shapes of one style merged into one actor each (a scene of 1000 sphere lights: one draw)."""
    groups: dict[tuple, list] = {}
    for s in shapes:
        if s.outside_only and not outside:
            continue
        if s.colour is None:  # per-vertex colours (the dome)
            plotter.add_mesh(s.poly, scalars="rgb", rgb=True, culling="front", lighting=False)
            continue
        groups.setdefault(s.style_key(), []).append(s)
    for group in groups.values():
        s = group[0]
        poly = s.poly if len(group) == 1 else pv.merge([g.poly for g in group])
        plotter.add_mesh(
            poly,
            color=s.colour,
            opacity=s.opacity,
            culling="back" if (s.cutaway and outside) else None,
            line_width=2,
            lighting=not s.kind.endswith("light") and s.kind != "camera frustum",
        )


def _outside_camera(plotter, scene, shapes) -> None:
    from .preview_geometry import bounds

    centre, extent = bounds(scene)
    m = scene.camera.to_world[0]
    forward, up = -m[:3, 2], m[:3, 1]
    right = np.cross(forward, up)
    d = -forward + 0.9 * up + 0.6 * right
    d /= np.linalg.norm(d)
    plotter.camera.position = tuple(centre + d * 2.0 * extent)
    plotter.camera.focal_point = tuple(centre)
    plotter.camera.up = tuple(up)
    plotter.camera.view_angle = 30.0
    fit = [s.poly.bounds for s in shapes if s.kind != "dome light"]
    lo = np.min([[b[0], b[2], b[4]] for b in fit], axis=0)
    hi = np.max([[b[1], b[3], b[5]] for b in fit], axis=0)
    plotter.reset_camera(bounds=(lo[0], hi[0], lo[1], hi[1], lo[2], hi[2]))


def _scene_camera(plotter, scene) -> None:
    cam = scene.camera.to_world[0]
    eye, forward, up = cam[:3, 3], -cam[:3, 2], cam[:3, 1]
    plotter.camera.position = tuple(eye)
    plotter.camera.focal_point = tuple(eye + forward)
    plotter.camera.up = tuple(up)
    plotter.camera.view_angle = math.degrees(2 * math.atan(scene.camera.tan_half_fov_y))
    plotter.camera.clipping_range = (max(scene.camera.near, 1e-3), scene.camera.far)


def render(pv, scene_path: str, out: str) -> None:
    from pipeline.usd.loader import load_scene

    from .preview_geometry import scene_shapes

    scene = load_scene(scene_path)
    shapes = scene_shapes(scene)
    w, h = scene.resolution
    height = int(np.clip(round(VIEW_W * h / w), 120, 2 * VIEW_W))
    plotter = pv.Plotter(off_screen=True, window_size=[2 * VIEW_W, height], shape=(1, 2), border=False)
    try:
        for col, outside in ((0, True), (1, False)):
            plotter.subplot(0, col)
            plotter.set_background(BACKGROUND)
            _add(pv, plotter, shapes, outside)
            plotter.add_text("from outside" if outside else "camera view", font_size=7, color="#cccccc")
            _outside_camera(plotter, scene, shapes) if outside else _scene_camera(plotter, scene)
        plotter.screenshot(out)
    finally:
        plotter.close()
    if not os.path.isfile(out) or os.path.getsize(out) == 0:
        raise OSError(f"VTK wrote no image to {out} (no working OpenGL: see VTK's errors above)")


def main(jobs_file: str) -> None:
    if os.environ["VTK_DEFAULT_OPENGL_WINDOW"] == "vtkEGLRenderWindow" and not ctypes.util.find_library("EGL"):
        fail("libEGL is not installed (Debian: apt-get install libegl1 libegl-mesa0)")
    try:
        import pyvista as pv
    except ImportError:
        from core.extras import not_installed

        fail(not_installed("pyvista"))
    pv.OFF_SCREEN = True
    for job in json.loads(open(jobs_file).read()):
        try:
            render(pv, job["scene"], job["out"])
            print(f"preview-ok: {job['out']}", flush=True)
        except Exception as e:  # one scene's problem is its own line, the rest still render
            print(f"preview-failed: {job['out']}: {type(e).__name__}: {e}".replace("\n", " "), flush=True)


if __name__ == "__main__":
    main(sys.argv[1])
