"""The shared resampling test vectors (tests/vectors/) through this backend's own Dr.Jit
resampling code: reservoirs.combine (the targets are given, as the passes give them) and
reservoirs.ris_candidate / ris_W (initial RIS, as the initial pass runs it). Cases of the same
shape (kind, candidate count, MIS, combine) run together, one case per lane.

    python -m renderers.mitsuba.vectors FILE.json   # prints the JSON of visreuse-embree-vectors
"""

from __future__ import annotations

import json
import sys
from collections import defaultdict

from .env import load
from .reservoirs import Reservoir, combine, ris_candidate, ris_W
from .vec import V3

mi, dr, _variant, _ = load()


def _floats(values) -> object:
    return mi.Float([float(x) for x in values])


def _initial(cases: list[dict]) -> list[dict]:
    m = len(cases[0]["p_hat"])
    width = len(cases)
    w_sum, sel_p = dr.zeros(mi.Float, width), dr.zeros(mi.Float, width)
    selected = dr.full(mi.Int32, -1, width)
    valid = dr.full(mi.Bool, True, width)
    for j in range(m):
        p_hat = _floats(c["p_hat"][j] for c in cases)
        pdf = _floats(c["p_src"][j] for c in cases)
        u = _floats(c["random"][j] for c in cases)
        w_sum, take = ris_candidate(w_sum, p_hat, pdf, m, u, valid)
        selected = dr.select(take, j, selected)
        sel_p = dr.select(take, p_hat, sel_p)
    W = ris_W(w_sum, sel_p)
    dr.eval(selected, w_sum, W)
    sel, ws, Ws = selected.numpy(), w_sum.numpy(), W.numpy()
    return [{"selected": int(sel[i]), "weight_sum": float(ws[i]), "W": float(Ws[i])} for i in range(width)]


def _resample(cases: list[dict]) -> list[dict]:
    n = len(cases[0]["candidates"])
    width = len(cases)
    cands = []
    for i in range(n):
        k = [c["candidates"][i] for c in cases]
        z = dr.zeros(mi.Float, width)
        cands.append(
            Reservoir(
                mi.Int32([r["sample"] for r in k]),
                z,
                z,
                _floats(r["W"] for r in k),
                _floats(r["M"] for r in k),
                _floats(r["vbar"] for r in k),
                V3(*(_floats(r["C"][j] for r in k) for j in range(3))),
                dr.zeros(mi.Int32, width),
                dr.full(mi.Float, -1.0, width),
                dr.full(mi.Float, -1.0, width),
            )
        )
    member = [dr.full(mi.Bool, True, width) for _ in range(n)]
    p = [[_floats(c["targets"][i][k] for c in cases) for k in range(n)] for i in range(n)]
    u = [_floats(c["random"][i] for c in cases) for i in range(n)]
    out = combine(cands, member, p, u, cases[0]["mis"], cases[0]["combine"] == "wis")
    selected = dr.full(mi.Int32, -1, width)
    for i in range(n):  # as visreuse-embree-vectors: the candidate whose sample was taken
        selected = dr.select((out.e >= 0) & (cands[i].e == out.e), i, selected)
    dr.eval(selected, out.e, out.W, out.M, out.vbar, out.C.x, out.C.y, out.C.z)
    a = [x.numpy() for x in (selected, out.e, out.W, out.M, out.vbar, out.C.x, out.C.y, out.C.z)]
    return [
        {
            "selected": int(a[0][i]),
            "sample": int(a[1][i]),
            "W": float(a[2][i]),
            "M": float(a[3][i]),
            "vbar": float(a[4][i]),
            "C": [float(a[5][i]), float(a[6][i]), float(a[7][i])],
        }
        for i in range(width)
    ]


def run_vectors(cases: list[dict]) -> list[dict]:
    """One result per case, in order, as visreuse-embree-vectors prints them."""
    groups = defaultdict(list)
    for index, c in enumerate(cases):
        if c["kind"] == "initial":
            key = ("initial", len(c["p_hat"]))
        else:
            key = ("resample", len(c["candidates"]), c["mis"], c["combine"])
        groups[key].append(index)
    results: list = [None] * len(cases)
    for key, indices in groups.items():
        batch = [cases[i] for i in indices]
        for i, r in zip(indices, _initial(batch) if key[0] == "initial" else _resample(batch)):
            results[i] = r
    return results


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: python -m renderers.mitsuba.vectors FILE.json")
    with open(sys.argv[1]) as f:
        print(json.dumps(run_vectors(json.load(f)["cases"])))
