"""The shared emitter vectors (tests/vectors/emitters.json, written by make_emitter_vectors.py
from core/emitter_shaping.py and core/environment.py): UsdLux shaping factors at the
cone's edges and beyond, dome samples through the texel alias table (a sun texel, a black row,
u at 0 and near 1), dome lookups, and textured emitter triangles' radiance at sampled points
(core/emission_texture.py: a mirror wrap, a black texel); the C++ (Embree), GLSL (Vulkan, through vectors.comp) and
Dr.Jit (Mitsuba) emitters compute the same values. float32 arithmetic against float64
expectations: rel 2e-4, abs 2e-5."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
from render_helpers import embree, require

from core.emission_texture import textured_radiance
from core.emitter_shaping import shaping_factor
from core.environment import dome_direction, dome_radiance
from core.ir import Texture

VECTORS = Path(__file__).parent / "vectors" / "emitters.json"


def load() -> dict:
    return json.loads(VECTORS.read_text())


def close(a, b) -> bool:
    return bool(np.allclose(np.asarray(a, float), np.asarray(b, float), rtol=2e-4, atol=2e-5))


def assert_computes(got: list) -> None:
    doc = load()
    assert len(got) == len(doc["cases"])
    for c, g in zip(doc["cases"], got):
        e = c["expected"]
        if c["kind"] == "dome":
            assert close(g["dir"], e["dir"]) and close(g["radiance"], e["radiance"]), c
            assert close(g["pdf"], e["pdf"]), c
        else:
            assert close(g, e), (c, g)


def test_the_vectors_cover_the_cases_they_claim():
    doc = load()
    shaping = [c["expected"] for c in doc["cases"] if c["kind"] == "shaping"]
    assert any(np.allclose(s, 0) for s in shaping) and any(np.allclose(s, 1) for s in shaping)
    assert any(0.05 < s[1] < 0.95 for s in shaping)  # the smoothstep band
    texels = np.asarray(doc["texels"])
    textured = next(i for i, r in enumerate(doc["records"]) if r[0] == 7 and r[2] > 0)
    picked = [c for c in doc["cases"] if c["kind"] == "dome" and c["emitter"] == textured]
    assert picked
    assert all(np.any(np.asarray(c["expected"]["radiance"]) > 0) for c in picked)  # never a black texel
    assert texels[:, 3].max() > 100 * np.median(texels[:, 3][texels[:, 3] > 0])  # the sun's pdf
    glow = [c["expected"] for c in doc["cases"] if c["kind"] == "textured"]
    assert len({c["emitter"] for c in doc["cases"] if c["kind"] == "textured"}) == 2  # both triangles
    assert any(np.allclose(g, 0) for g in glow) and sum(np.all(np.asarray(g) > 0) for g in glow) > 40


def test_python_definitions_reproduce_the_vectors_from_the_float32_records():
    doc = load()
    records, texels = np.asarray(doc["records"], float), np.asarray(doc["texels"], float)
    textures = [
        Texture("", np.asarray(t["pixels"], np.float32).reshape(t["height"], t["width"], 3), t["wrap_s"], t["wrap_t"])
        for t in doc["textures"]
    ]
    got = []
    for c in doc["cases"]:
        r = records[c["emitter"]]
        if c["kind"] == "shaping":
            got.append(shaping_factor(r, np.asarray(c["dir"])[None])[0].tolist())
        elif c["kind"] == "dome":
            d, rad, pdf = dome_direction(r, texels, c["u"], c["v"])
            got.append({"dir": d.tolist(), "radiance": rad.tolist(), "pdf": pdf})
        elif c["kind"] == "textured":
            got.append(textured_radiance(r, textures, c["u"], c["v"]).tolist())
        else:
            got.append(dome_radiance(r, texels, np.asarray(c["dir"])).tolist())
    assert_computes(got)


def test_cpp_emitters_compute_the_vectors():
    exe = embree().binary().with_name("visreuse-embree-vectors")
    out = subprocess.run([str(exe), str(VECTORS)], capture_output=True, text=True, check=True).stdout
    assert_computes(json.loads(out))


def test_drjit_emitters_compute_the_vectors():
    require("mitsuba")
    from renderers.mitsuba.emitter_vectors import run_emitter_vectors

    assert_computes(run_emitter_vectors(load()))


def test_glsl_emitters_compute_the_vectors():
    """emitters.glsl's shapingFactor / domeDirection / domeRadiance through shaders/vectors.comp
    (the texel table read from the input buffer instead of the Environment binding)."""
    exe = require("vulkan").binary().with_name("visreuse-vulkan-vectors")
    out = subprocess.run([str(exe), str(VECTORS)], capture_output=True, text=True, check=True).stdout
    assert_computes(json.loads(out))
