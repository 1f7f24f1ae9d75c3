"""The shared emitter vectors (tests/vectors/emitters.json, written by make_emitter_vectors.py
from core/emitter_shaping.py and core/environment.py): UsdLux shaping factors at the
cone's edges and beyond, dome samples through the texel alias table (a sun texel, a black row,
u at 0 and near 1), dome lookups, and textured emitter triangles' radiance at sampled points
(core/emission_texture.py: a mirror wrap, a black texel), and sphere lights' points drawn in the
cone they subtend at x with their area pdfs (core/sphere_light.py: x near, far, on and inside the
sphere, a point on the far side, a radius of 0); the C++ (Embree), GLSL (Vulkan, through vectors.comp) and
Dr.Jit (Mitsuba) emitters compute the same values. float32 arithmetic against float64
expectations: rel 2e-4, abs 2e-5 (a sphere's pdf at the backend's own point)."""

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
from core.sphere_light import sample_visible_sphere, sphere_area_pdf, sphere_point, sphere_point_pdf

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
        elif c["kind"] == "sphere":
            # the pdf at the backend's own point: 1 / d^2 near the sphere turns float32's
            # spacing of the point into more than rtol of pdf, the same in f and the pdf
            r = doc["records"][c["emitter"]]
            at_point = sphere_point_pdf(r[1:4], r[16], c["x"], g["point"])
            assert close(g["point"], e["point"]) and close(g["pdf"], at_point), (c, g)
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


def test_the_sphere_vectors_cover_the_degenerate_cases():
    """Inside and on the sphere the whole area (pdf 1 / area) and (u, v) kept; a far-side point
    and a radius of 0 have pdf 0; outside, a drawn point is on the side x sees (pdf > 0) and the
    pdf is cos(theta_y) / (d^2 Omega), whose reciprocal times cos(theta_y) / d^2 is Omega."""
    doc = load()
    records = np.asarray(doc["records"], float)
    spheres = [c for c in doc["cases"] if c["kind"] == "sphere"]
    whole, far_side, zero_radius, drawn = 0, 0, 0, 0
    for c in spheres:
        r = records[c["emitter"]]
        centre, radius, x = r[1:4], r[16], np.asarray(c["x"])
        pdf, q = c["expected"]["pdf"], np.asarray(c["expected"]["point"])
        if radius == 0:
            zero_radius += pdf == 0
        elif np.linalg.norm(x - centre) <= radius:
            assert np.isclose(pdf, 1 / (4 * np.pi * radius**2))
            whole += 1
        elif not c["sampled"] and pdf == 0:
            far_side += 1
        elif c["sampled"]:
            w = q - x
            d2 = w @ w
            cos_y = -((q - centre) / radius) @ w / np.sqrt(d2)
            sin2 = radius**2 / ((x - centre) @ (x - centre))
            omega = 2 * np.pi * sin2 / (1 + np.sqrt(1 - sin2))
            assert pdf > 0 and np.isclose(cos_y / d2 / pdf, omega, rtol=1e-6), c
            drawn += 1
    assert whole >= 16 and far_side >= 2 and zero_radius == 1 and drawn >= 60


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
        elif c["kind"] == "sphere":
            u, v = sample_visible_sphere(r[1:4], r[16], c["x"], c["u"], c["v"]) if c["sampled"] else (c["u"], c["v"])
            got.append(
                {
                    "point": sphere_point(r[1:4], r[16], u, v).tolist(),
                    "pdf": sphere_area_pdf(r[1:4], r[16], c["x"], u, v),
                }
            )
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
