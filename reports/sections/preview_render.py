"""Render a pyvista off-screen preview of a scene's IR: `python -m reports.sections.preview_render
SCENE.usda OUT.png`. Run in a subprocess by preview.py so a GL driver crash cannot take the
report down. Meshes in their albedo, lights as yellow markers with their -Z emission direction,
the view from the scene camera (frame 0)."""

from __future__ import annotations

import ctypes.util
import math
import os
import sys

os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")

import numpy as np  # noqa: E402


def world(m: np.ndarray, p: np.ndarray) -> np.ndarray:
    return p @ m[:3, :3].T + m[:3, 3]


def fail(cause: str) -> None:
    """The last stderr line is the cause preview.py shows; VTK's own lines come before it."""
    print(f"preview: {cause}", file=sys.stderr)
    sys.exit(1)


def render(scene_path: str, out: str, size=(480, 270)) -> None:
    if os.environ["VTK_DEFAULT_OPENGL_WINDOW"] == "vtkEGLRenderWindow" and not ctypes.util.find_library("EGL"):
        fail("libEGL is not installed (Debian: apt-get install libegl1 libegl-mesa0)")
    try:
        import pyvista as pv
    except ImportError:
        from core.extras import not_installed

        fail(not_installed("pyvista"))
    from pipeline.usd_loader import load_scene

    pv.OFF_SCREEN = True
    scene = load_scene(scene_path)
    plotter = pv.Plotter(off_screen=True, window_size=list(size))
    plotter.set_background("#202428")
    for mesh in scene.meshes:
        pts = world(mesh.to_world[0], mesh.positions.astype(np.float64))
        faces = np.hstack([np.full((len(mesh.indices), 1), 3), mesh.indices.astype(np.int64)]).ravel()
        emissive = bool(np.any(mesh.emission > 0))
        colour = (
            np.clip(mesh.emission / max(mesh.emission.max(), 1e-9), 0, 1) if emissive else np.clip(mesh.albedo, 0, 1)
        )
        plotter.add_mesh(pv.PolyData(pts, faces), color=tuple(colour), smooth_shading=False)
    for light in scene.lights:
        m = light.to_world[0]
        pos, direction = m[:3, 3], -m[:3, 2]
        plotter.add_mesh(pv.Sphere(radius=0.05, center=pos), color="yellow")
        if light.type != "distant":
            plotter.add_mesh(
                pv.Arrow(start=pos, direction=direction / (np.linalg.norm(direction) or 1), scale=0.4), color="orange"
            )
    cam = scene.camera.to_world[0]
    eye, forward, up = cam[:3, 3], -cam[:3, 2], cam[:3, 1]
    plotter.camera.position = tuple(eye)
    plotter.camera.focal_point = tuple(eye + forward)
    plotter.camera.up = tuple(up)
    plotter.camera.view_angle = math.degrees(2 * math.atan(scene.camera.tan_half_fov_y))
    plotter.screenshot(out)
    plotter.close()
    if not os.path.isfile(out) or os.path.getsize(out) == 0:
        fail(f"VTK wrote no image to {out} (no working OpenGL: see VTK's errors above)")


if __name__ == "__main__":
    render(sys.argv[1], sys.argv[2])
