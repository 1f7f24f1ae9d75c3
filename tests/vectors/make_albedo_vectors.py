"""Writes tests/vectors/albedo.json: shading-albedo lookups (corner colours, uvs, barycentrics, a
texture with each wrap mode) and their expected RGB, computed by core/albedo.py (the readable
definition). The hand-made cases at the top say in `why` what they pin.
Run: .venv/bin/python tests/vectors/make_albedo_vectors.py"""

from __future__ import annotations

import json
import random
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from core.albedo import surface_albedo  # noqa: E402

# (width, height, wrap_s, wrap_t): every wrap mode on both axes, two mixed, a 1x1 image.
TEXTURES = [
    (3, 2, "repeat", "repeat"),
    (2, 3, "clamp", "clamp"),
    (4, 3, "mirror", "mirror"),
    (3, 3, "black", "black"),
    (2, 2, "repeat", "black"),
    (3, 2, "mirror", "clamp"),
    (1, 1, "clamp", "clamp"),
]
CENTRE = (1 / 3, 1 / 3, 1 / 3)


def textures(rng: random.Random) -> list[dict]:
    out = []
    for w, h, ws, wt in TEXTURES:
        pixels = [round(rng.uniform(0.05, 1.0), 4) for _ in range(w * h * 3)]
        out.append({"width": w, "height": h, "wrap_s": ws, "wrap_t": wt, "pixels": pixels})
    return out


def pixels_of(t: dict) -> np.ndarray:
    return np.array(t["pixels"], np.float64).reshape(t["height"], t["width"], 3)


def case(texs, why, albedo, corners, uvs, texture, bary) -> dict:
    tex = None if texture is None else (pixels_of(texs[texture]), texs[texture]["wrap_s"], texs[texture]["wrap_t"])
    expected = surface_albedo(albedo, corners, uvs, tex, bary)
    return {
        "kind": "albedo",
        "why": why,
        "albedo": list(albedo),
        "corner_albedo": corners,
        "uvs": uvs,
        "texture": texture,
        "barycentrics": list(bary),
        "expected": [float(x) for x in expected],
    }


def flat_uv(u, v):
    return [[u, v], [u, v], [u, v]]


def hand(texs) -> list[dict]:
    t0 = texs[0]
    w, h = t0["width"], t0["height"]
    white = [1.0, 1.0, 1.0]
    return [
        case(texs, "no corner colours, no texture: the constant albedo", [0.2, 0.5, 0.8], None, None, None, CENTRE),
        case(
            texs,
            "corner colours at a vertex: that corner's colour",
            white,
            [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
            None,
            None,
            (0.0, 1.0, 0.0),
        ),
        case(
            texs,
            "corner colours at the centroid: their mean",
            white,
            [[0.9, 0.0, 0.3], [0.0, 0.6, 0.3], [0.3, 0.3, 0.3]],
            None,
            None,
            CENTRE,
        ),
        case(
            texs,
            "uv at the centre of texel (0, top row): image row 0 is the top, v points up",
            white,
            None,
            flat_uv(0.5 / w, 1 - 0.5 / h),
            0,
            CENTRE,
        ),
        case(
            texs,
            "uv at the centre of texel (last column, bottom row)",
            white,
            None,
            flat_uv(1 - 0.5 / w, 0.5 / h),
            0,
            CENTRE,
        ),
        case(
            texs,
            "repeat: uv shifted by whole periods reads the same texel",
            white,
            None,
            flat_uv(0.5 / w + 2, 1 - 0.5 / h - 3),
            0,
            CENTRE,
        ),
        case(
            texs,
            "black: the corner uv (0, 0) blends one edge texel with three black ones",
            white,
            None,
            flat_uv(0.0, 0.0),
            3,
            CENTRE,
        ),
        case(texs, "black: far outside the image is 0", white, None, flat_uv(-1.5, 2.5), 3, CENTRE),
        case(texs, "clamp: far outside reads the corner texel", white, None, flat_uv(-4.0, -4.0), 1, CENTRE),
        case(
            texs,
            "corner colours times the texture",
            [0.1, 0.1, 0.1],
            [[0.5, 0.5, 0.5], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
            [[0, 0], [1, 0], [0, 1]],
            2,
            (0.2, 0.5, 0.3),
        ),
    ]


def main() -> None:
    rng = random.Random(20261215)
    texs = textures(rng)
    cases = hand(texs)
    for t in range(len(texs)):
        for k in range(8):
            corners = [[round(rng.uniform(0, 1), 4) for _ in range(3)] for _ in range(3)] if k % 2 else None
            uvs = [[round(rng.uniform(-1.7, 2.7), 5), round(rng.uniform(-1.7, 2.7), 5)] for _ in range(3)]
            a, b = rng.random(), rng.random()
            if a + b > 1:
                a, b = 1 - a, 1 - b
            bary = (1 - a - b, a, b)
            cases.append(
                case(
                    texs,
                    f"random uvs on texture {t} ({texs[t]['wrap_s']}/{texs[t]['wrap_t']})",
                    [0.7, 0.8, 0.9],
                    corners,
                    uvs,
                    t,
                    bary,
                )
            )
    out = Path(__file__).with_name("albedo.json")
    out.write_text(
        json.dumps(
            {"format": "visreuse-vectors", "version": 1, "kind": "albedo", "textures": texs, "cases": cases}, indent=1
        )
        + "\n"
    )
    print(f"{len(cases)} cases, {len(texs)} textures -> {out}")


if __name__ == "__main__":
    main()
