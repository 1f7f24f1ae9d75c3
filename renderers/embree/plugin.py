"""The `embree` backend: renderers/embree/src, a C++17 binary on Embree 3 (CPU, all cores)."""

from __future__ import annotations

from ..base import SCENE_FEATURES
from ..native import NativeBinaryRenderer

# Scene features (core.features) the binary renders.
FEATURES = SCENE_FEATURES


class EmbreeRenderer(NativeBinaryRenderer):
    name = "embree"
    binary_name = "visreuse-embree"
    build_folder = "embree"
    env_override = "VISREUSE_EMBREE_BIN"
    features = FEATURES
    instancing = "instanced"  # one RTCScene per prototype, an instance geometry per row
