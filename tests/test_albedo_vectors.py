"""The shared albedo lookup vectors (tests/vectors/albedo.json): core/albedo.py (the readable
definition that wrote them), the C++ lookup (native_common/albedo.cpp, Embree), the GLSL one
(shaders/albedo.glsl, Vulkan) and the Dr.Jit one (renderers/mitsuba/albedo.py) compute the same
RGB for the same corner colours, uvs, barycentrics and texture."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
from render_helpers import embree, require

from core.albedo import surface_albedo, texture_lookup

VECTORS = Path(__file__).parent / "vectors" / "albedo.json"
# Float32 arithmetic on values <= 1 with uvs up to |2.7| x 4 texels: the bilinear fractions carry
# ~1e-6 relative error; 1e-4 absolute leaves margin and still catches a wrong texel (>= 1e-2 apart).
ATOL = 1e-4


def load() -> dict:
    return json.loads(VECTORS.read_text())


def pixels(t: dict) -> np.ndarray:
    return np.array(t["pixels"], np.float64).reshape(t["height"], t["width"], 3)


def test_definition_pins_orientation_and_wrap_modes():
    img = np.zeros((2, 2, 3))
    img[0, 0] = (1, 0, 0)  # top-left
    img[1, 1] = (0, 0, 1)  # bottom-right
    assert np.allclose(texture_lookup(img, "clamp", "clamp", 0.25, 0.75), (1, 0, 0))
    assert np.allclose(texture_lookup(img, "clamp", "clamp", 0.75, 0.25), (0, 0, 1))
    # Halfway between the two left texels: half of the red one.
    assert np.allclose(texture_lookup(img, "clamp", "clamp", 0.25, 0.5), (0.5, 0, 0))
    assert np.allclose(texture_lookup(img, "repeat", "repeat", 1.25, -0.25), (1, 0, 0))
    assert np.allclose(texture_lookup(img, "mirror", "mirror", -0.25, 1.25), (1, 0, 0))  # reflected at 0 and 1
    assert np.allclose(texture_lookup(img, "black", "black", 0.25, 1.0), (0.5, 0, 0))  # edge: half black
    assert np.allclose(texture_lookup(img, "black", "black", 0.25, 1.25), (0, 0, 0))


def test_python_definition_reproduces_the_vectors():
    doc = load()
    for c in doc["cases"]:
        t = None if c["texture"] is None else doc["textures"][c["texture"]]
        tex = None if t is None else (pixels(t), t["wrap_s"], t["wrap_t"])
        got = surface_albedo(c["albedo"], c["corner_albedo"], c["uvs"], tex, c["barycentrics"])
        assert np.allclose(got, c["expected"], atol=1e-12), c["why"]


def assert_computes_the_vectors(got: list) -> None:
    cases = load()["cases"]
    assert len(got) == len(cases)
    for c, g in zip(cases, got):
        assert np.allclose(g["rgb"], c["expected"], atol=ATOL), (c["why"], g["rgb"], c["expected"])


def run_json(exe: Path) -> list:
    return json.loads(subprocess.run([str(exe), str(VECTORS)], capture_output=True, text=True, check=True).stdout)


def test_cpp_lookup_computes_the_vectors():
    assert_computes_the_vectors(run_json(embree().binary().with_name("visreuse-embree-vectors")))


def test_glsl_lookup_computes_the_vectors():
    """shaders/albedo.glsl through shaders/vectors.comp on the Vulkan backend's device."""
    assert_computes_the_vectors(run_json(require("vulkan").binary().with_name("visreuse-vulkan-vectors")))


def test_drjit_lookup_computes_the_vectors():
    require("mitsuba")
    from renderers.mitsuba.albedo import run_albedo_vectors

    assert_computes_the_vectors(run_albedo_vectors(load()))
