"""tests/vectors/emitters.json through this backend's Dr.Jit emitters (emitters.py): the shaping
factor, dome samples and dome lookups, sphere lights' points drawn in their cone, one case per lane, printed as visreuse-embree-vectors does.

    python -m renderers.mitsuba.emitter_vectors FILE.json
"""

from __future__ import annotations

import json
import sys

import numpy as np

from .emitters import EmitterTable, sample_visible_sphere, shaping_factor, sphere_cone
from .env import load
from .vec import V3

mi, dr, _variant, _ = load()


def _v3(rows) -> object:
    a = np.asarray(rows, dtype=np.float32).reshape(-1, 3)
    return V3(mi.Float(a[:, 0]), mi.Float(a[:, 1]), mi.Float(a[:, 2]))


def _rows(v) -> list:
    dr.eval(v)
    return np.stack([v.x.numpy(), v.y.numpy(), v.z.numpy()], -1).tolist()


def run_emitter_vectors(doc: dict) -> list:
    textures = [
        (np.asarray(t["pixels"], np.float32).reshape(t["height"], t["width"], 3), t["wrap_s"], t["wrap_t"])
        for t in doc.get("textures", [])
    ]
    E = EmitterTable(
        np.asarray(doc["records"], np.float32), texels=np.asarray(doc["texels"], np.float32), textures=textures
    )
    cases = doc["cases"]
    results: list = [None] * len(cases)
    by_kind: dict[str, list[int]] = {}
    for i, c in enumerate(cases):
        by_kind.setdefault(c["kind"], []).append(i)
    if "shaping" in by_kind:
        idx = by_kind["shaping"]
        e = mi.Int32([cases[i]["emitter"] for i in idx])
        on = dr.full(mi.Bool, True, len(idx))

        def g(arr):
            return E._g(arr, e, on)

        f = shaping_factor(
            g(E.axis), g(E.cutoff), g(E.start), g(E.focus), g(E.tint), g(E.shaped), _v3([cases[i]["dir"] for i in idx])
        )
        for i, r in zip(idx, _rows(f)):
            results[i] = r
    if "dome" in by_kind:
        idx = by_kind["dome"]
        e = mi.Int32([cases[i]["emitter"] for i in idx])
        u, v = mi.Float([cases[i]["u"] for i in idx]), mi.Float([cases[i]["v"] for i in idx])
        d, radiance, pdf = E.dome_direction(e, u, v, dr.full(mi.Bool, True, len(idx)))
        dr.eval(pdf)
        for i, dd, rr, p in zip(idx, _rows(d), _rows(radiance), pdf.numpy().tolist()):
            results[i] = {"dir": dd, "radiance": rr, "pdf": p}
    if "textured" in by_kind:
        idx = by_kind["textured"]
        e = mi.Int32([cases[i]["emitter"] for i in idx])
        u, v = mi.Float([cases[i]["u"] for i in idx]), mi.Float([cases[i]["v"] for i in idx])
        for i, r in zip(idx, _rows(E.radiance_at(e, u, v, dr.full(mi.Bool, True, len(idx))))):
            results[i] = r
    if "sphere" in by_kind:
        idx = by_kind["sphere"]
        e = mi.Int32([cases[i]["emitter"] for i in idx])
        on = dr.full(mi.Bool, True, len(idx))
        x = _v3([cases[i]["x"] for i in idx])
        u, v = mi.Float([cases[i]["u"] for i in idx]), mi.Float([cases[i]["v"] for i in idx])
        whole, axis, sin2, one_minus_cos = sphere_cone(E._g(E.p, e, on), E._g(E.param, e, on), x)
        cone = mi.Bool([cases[i]["sampled"] for i in idx]) & ~whole
        su, sv = sample_visible_sphere(axis, dr.select(cone, sin2, 0.0), one_minus_cos, u, v)
        q, _, _ = E.point_on(e, dr.select(cone, su, u), dr.select(cone, sv, v), on)
        pdf = E.sphere_point_pdf(e, x, q, on)
        dr.eval(pdf)
        for i, qq, p in zip(idx, _rows(q), pdf.numpy().tolist()):
            results[i] = {"point": qq, "pdf": p}
    for i in by_kind.get("background", []):
        results[i] = _rows(E.dome_radiance(cases[i]["emitter"], _v3([cases[i]["dir"]])))[0]
    return results


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: python -m renderers.mitsuba.emitter_vectors FILE.json")
    with open(sys.argv[1]) as f:
        print(json.dumps(run_emitter_vectors(json.load(f))))
