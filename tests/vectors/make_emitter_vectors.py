"""Writes tests/vectors/emitters.json: UsdLux shaping factors, dome samples, textured emitter
triangles' radiance and sphere lights' points drawn in their visible cone with their pdfs, with
their expected values from core/emitter_shaping.py, core/environment.py,
core/emission_texture.py and core/sphere_light.py (the readable definitions), for the
C++ (native_common/emitters.cpp), GLSL and Dr.Jit emitters to reproduce.
The records and the texel table are real ones (core/emitters.py, environment_table) of a
small scene built here. Run: .venv/bin/python tests/vectors/make_emitter_vectors.py"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from core.emission_texture import textured_radiance  # noqa: E402
from core.emitter_shaping import shaping_factor  # noqa: E402
from core.emitters import emitter_records  # noqa: E402
from core.environment import dome_direction, dome_radiance, environment_table  # noqa: E402
from core.ir import Camera, Light, Mesh, Scene, Shaping, Texture  # noqa: E402
from core.sphere_light import sample_visible_sphere, sphere_area_pdf, sphere_point  # noqa: E402


def rotation_x(deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    m = np.eye(4)
    m[1:3, 1:3] = [[c, -s], [s, c]]
    return m


def translation(x: float, y: float, z: float) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m[None]


def zero_radius_sphere() -> np.ndarray:
    """A sphere record of radius 0 (the loader makes such a light a point; a record like it
    emits nothing, has power 0 and is never picked): its pdf is 0 wherever it is asked."""
    r = np.zeros(32)
    r[0], r[1:4], r[13:16] = 2, (0.5, 0.5, 0.5), (1.0, 1.0, 1.0)
    return r[None]


def sphere_cases(records: np.ndarray) -> list[dict]:
    """Points drawn in the cone each sphere subtends at x, from x at several distances (far: a
    cone below float32's 1 - cos resolution; near: just off the surface), from x on and inside
    the sphere (the whole area), and given points on the far and near sides."""
    rng = np.random.default_rng(28)
    cases = []
    for e in [int(i) for i in np.nonzero(records[:, 0] == 2)[0]]:
        c, r = records[e, 1:4], float(records[e, 16])
        if r == 0:
            x = c + np.array([0.3, 0.0, 0.0])
            cases += [{"emitter": e, "x": x.tolist(), "u": 0.3, "v": 0.6, "sampled": True}]
            continue
        axes = rng.normal(size=(3, 3))
        axes /= np.linalg.norm(axes, axis=1, keepdims=True)
        xs = [c + axes[0] * r * k for k in (1.01, 1.05, 3.0, 4000.0)] + [c + axes[1] * r * 0.5, c]
        xs.append(c + np.array([0.0, 0.0, r]))  # on the sphere: exact in float32
        for x in xs:
            for u1, u2 in [(0.0, 0.0), (0.999, 0.5)] + [tuple(p) for p in rng.uniform(size=(6, 2))]:
                cases.append({"emitter": e, "x": x.tolist(), "u": u1, "v": u2, "sampled": True})
        x = c + axes[2] * r * 2.0
        for sign in (1.0, -1.0):  # given points: about the nearest one and about the farthest one
            n = sign * axes[2] + 0.1 * axes[0]
            n /= np.linalg.norm(n)
            u, v = 0.5 * (1.0 - n[2]), (np.arctan2(n[1], n[0]) / (2 * np.pi)) % 1.0
            cases.append({"emitter": e, "x": x.tolist(), "u": float(u), "v": float(v), "sampled": False})
    for case in cases:
        e = records[case["emitter"]]
        c, r = e[1:4], float(e[16])
        u, v = case["u"], case["v"]
        if case["sampled"]:
            u, v = sample_visible_sphere(c, r, case["x"], u, v)
        case["kind"] = "sphere"
        case["expected"] = {
            "point": sphere_point(c, r, u, v).tolist(),
            "pdf": sphere_area_pdf(c, r, case["x"], u, v),
        }
    return cases


def scene() -> Scene:
    rng = np.random.default_rng(18)
    sky = rng.uniform(0.0, 1.0, (6, 12, 3)).astype(np.float32)
    sky[1, 3] = 500.0  # a sun: most of the alias table aliases to it
    sky[4, :] = 0.0  # a black row: never sampled
    tilt = rotation_x(25.0)[None]
    lights = [
        Light(
            "/Spot",
            "sphere",
            tilt,
            np.array([2.0, 1.0, 0.5]),
            radius=0.1,
            shaping=Shaping(30.0, 0.4, 2.0, np.array([0.2, 0.0, 0.5])),
        ),
        Light(
            "/HardSpot",
            "rect",
            np.eye(4)[None],
            np.ones(3),
            width=1,
            height=1,
            shaping=Shaping(10.0, 0.0, 0.0, np.zeros(3)),
        ),
        Light("/Dome", "dome", rotation_x(-40.0)[None], np.array([1.5, 1.0, 0.8]), texture=sky),
        Light("/Sky", "dome", np.eye(4)[None], np.array([0.3, 0.4, 0.5])),
        # sphere lights (core/sphere_light.py): centres and radii exact in float32 (a point on
        # the sphere is on it in every backend's arithmetic), coordinates of the radius's scale
        # (float32's spacing at |x| is what limits d near the sphere, not the formulas)
        Light("/Bulb", "sphere", translation(0.25, 0.5, -0.125), np.array([3.0, 2.0, 1.0]), radius=0.25),
        Light(
            "/Tiny",
            "sphere",
            translation(0.015625, -0.0078125, 0.0234375),
            np.array([50.0, 50.0, 40.0]),
            radius=0.0078125,
        ),
    ]
    cam = Camera("/Cam", np.eye(4)[None], 0.5, 0.1, 100.0)
    # A textured emitter quad (two triangles): a 3 x 2 mirror-wrapped texture with a black
    # texel, uvs past [0, 1] so that the wrap shows.
    glow = rng.uniform(0.1, 2.0, (2, 3, 3)).astype(np.float32)
    glow[1, 0] = 0.0
    corners = np.array([[0, 0, 1], [1, 0, 1], [1, 1, 1.2], [0, 1, 1]], np.float32)
    indices = np.array([[0, 1, 2], [0, 2, 3]], np.uint32)
    uv = np.array([[-0.4, -0.3], [1.3, -0.3], [1.3, 1.6], [-0.4, 1.6]], np.float32)
    mesh = Mesh(
        "/Glow",
        corners,
        indices,
        np.eye(4)[None],
        np.zeros(3),
        np.array([1.5, 1.0, 0.5]),
        uvs=uv[indices],
        emission_texture=0,
    )
    return Scene("vectors", (4, 4), 1, 24.0, cam, [mesh], lights, textures=[Texture("/glow", glow, "mirror", "mirror")])


def main() -> None:
    s = scene()
    records = np.concatenate([emitter_records(s, 0).astype(np.float64), zero_radius_sphere()])
    texels = environment_table(s).astype(np.float64)
    rng = np.random.default_rng(5)
    cases = []
    shaped = [int(i) for i in np.nonzero(records[:, 29] != 0)[0]]
    domes = [int(i) for i in np.nonzero(records[:, 0] == 7)[0]]
    for e in shaped:
        axis = records[e, 20:23]
        dirs = [axis, -axis] + list(rng.normal(size=(30, 3)))
        cutoff = records[e, 23]
        perp = np.cross(axis, [1.0, 0.0, 0.0])
        perp /= np.linalg.norm(perp)
        start = records[e, 24]
        # the cone's edges (not on them: float32 rounding decides there), its soft band, the horizon
        band = [0.5 * (cutoff + start)] if start < 0.99 * cutoff else []
        for theta in [cutoff * 0.999, cutoff * 1.001, start * 0.999, np.pi / 2] + band:
            dirs.append(np.cos(theta) * axis + np.sin(theta) * perp)
        for d in dirs:
            d = np.asarray(d, dtype=np.float64) / np.linalg.norm(d)
            cases.append(
                {
                    "kind": "shaping",
                    "emitter": e,
                    "dir": d.tolist(),
                    "expected": shaping_factor(records[e], d[None])[0].tolist(),
                }
            )
    uv = [(0.0, 0.0), (0.999999, 0.999999), (0.5, 0.5)] + [tuple(x) for x in rng.uniform(size=(40, 2))]
    for e in domes:
        for u, v in uv:
            d, radiance, pdf = dome_direction(records[e], texels, u, v)
            cases.append(
                {
                    "kind": "dome",
                    "emitter": e,
                    "u": u,
                    "v": v,
                    "expected": {"dir": d.tolist(), "radiance": radiance.tolist(), "pdf": pdf},
                }
            )
        for d in rng.normal(size=(20, 3)):
            d = d / np.linalg.norm(d)
            cases.append(
                {
                    "kind": "background",
                    "emitter": e,
                    "dir": d.tolist(),
                    "expected": dome_radiance(records[e], texels, d).tolist(),
                }
            )
    textured = [int(i) for i in np.nonzero(records[:, 31] != 0)[0]]
    f32 = records.astype(np.float32).astype(np.float64)  # the records every backend reads
    for e in textured:
        for u, v in [(0.0, 0.0), (0.999999, 0.5), (0.25, 0.75)] + [tuple(x) for x in rng.uniform(size=(40, 2))]:
            radiance = textured_radiance(f32[e], s.textures, u, v)
            cases.append({"kind": "textured", "emitter": e, "u": u, "v": v, "expected": radiance.tolist()})
    cases += sphere_cases(f32)
    doc = {
        "kind": "emitters",
        "records": records.astype(np.float32).tolist(),
        "texels": texels.astype(np.float32).tolist(),
        "textures": [
            {
                "width": t.pixels.shape[1],
                "height": t.pixels.shape[0],
                "wrap_s": t.wrap_s,
                "wrap_t": t.wrap_t,
                "pixels": t.pixels.astype(np.float64).ravel().tolist(),
            }
            for t in s.textures
        ],
        "cases": cases,
    }
    out = Path(__file__).with_name("emitters.json")
    out.write_text(json.dumps(doc, indent=0) + "\n")
    print(f"{out}: {len(cases)} cases")


if __name__ == "__main__":
    main()
