"""The scene features a backend must support, read from the IR (compared with
Renderer.features; the names are renderers/base.py SCENE_FEATURES)."""

from __future__ import annotations

from .ir import Scene


def features(scene: Scene) -> set[str]:
    """Scene features a backend must support (compared with Renderer.features)."""
    found = {light.type for light in scene.lights}
    if any(light.shaping is not None for light in scene.lights):
        found.add("shaping")  # UsdLux.ShapingAPI spots
    if scene.emissive_meshes:
        found.add("emissive_mesh")
    if any(m.corner_albedo is not None or m.albedo_texture is not None for m in scene.shaded_meshes):
        found.add("varying_albedo")  # per-corner colours or a texture (docs/interchange.md)
    if scene.vpl is not None:
        found.add("vpl")
    if any(light.light_link is not None for light in scene.lights):
        found.add("light_linking")  # UsdLux collection:lightLink (core/light_links.py)
    if scene.animated:
        found.add("animation")
    if scene.camera_animated:
        found.add("camera_motion")
    return found
