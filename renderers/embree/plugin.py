"""The `embree` backend: renderers/embree/src, a C++17 binary on Embree 3 (CPU, all cores)."""

from __future__ import annotations

from ..native import NativeBinaryRenderer

# Scene features (pipeline.plan.features) the binary renders.
FEATURES = frozenset(
    {
        "rect",
        "disk",
        "sphere",
        "distant",
        "point",
        "dome",
        "shaping",
        "varying_albedo",
        "emissive_mesh",
        "vpl",
        "animation",
        "camera_motion",
    }
)


class EmbreeRenderer(NativeBinaryRenderer):
    name = "embree"
    binary_name = "visreuse-embree"
    build_folder = "embree"
    env_override = "VISREUSE_EMBREE_BIN"
    features = FEATURES
