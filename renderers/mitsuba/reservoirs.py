"""Per-pixel reservoirs as Dr.Jit arrays (renderers/embree/src/reservoir.h), kept across frames,
and the wavefront form of the resampling algebra of renderers/resampling.py / resampling.cpp:
MIS weights (balance, pairwise, 1/M), weighted selection, and the visibility estimate chained
as the WIS average (tokuyoshi2024) or taken from the selected candidate (wyman2021).

A candidate set is a Python list: index 0 the canonical reservoir (always a member), then
neighbours with a per-lane `member` mask (a skipped neighbour is not in that pixel's set)."""

from __future__ import annotations

from dataclasses import dataclass, fields

from .env import load
from .vec import V3, select3

mi, dr, _variant, _ = load()


@dataclass
class Reservoir:
    e: object  # Int32 emitter of the light sample, -1: none
    u: object
    v: object
    W: object
    M: object
    vbar: object
    C: object  # Vector3f
    age: object  # Int32
    ox: object  # origin pixel (float, as reservoir.h)
    oy: object

    @classmethod
    def empty_of(cls, n: int) -> Reservoir:
        z = dr.zeros(mi.Float, n)
        return cls(
            dr.full(mi.Int32, -1, n),
            z,
            z,
            z,
            z,
            z,
            V3(z, z, z),
            dr.zeros(mi.Int32, n),
            dr.full(mi.Float, -1.0, n),
            dr.full(mi.Float, -1.0, n),
        )

    def empty(self):
        return (self.e < 0) | ~(self.W > 0)

    def finite(self):
        return (
            dr.isfinite(self.W)
            & dr.isfinite(self.M)
            & dr.isfinite(self.vbar)
            & dr.isfinite(self.C.x + self.C.y + self.C.z)
        )

    def replace(self, **kw) -> Reservoir:
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        d.update(kw)
        return Reservoir(**d)

    def clear_sample(self, mask) -> Reservoir:
        """reservoir.h clearSample where mask: no sample, W = vbar = C = 0; M, age, origin kept."""
        z = mi.Float(0)
        return self.replace(
            e=dr.select(mask, -1, self.e),
            W=dr.select(mask, z, self.W),
            vbar=dr.select(mask, z, self.vbar),
            C=select3(mask, V3(0, 0, 0), self.C),
        )

    @staticmethod
    def where(mask, a: Reservoir, b: Reservoir) -> Reservoir:
        out = {}
        for f in fields(Reservoir):
            x, y = getattr(a, f.name), getattr(b, f.name)
            out[f.name] = select3(mask, x, y) if f.name == "C" else dr.select(mask, x, y)
        return Reservoir(**out)

    def gather(self, index, active) -> Reservoir:
        out = {}
        for f in fields(Reservoir):
            x = getattr(self, f.name)
            out[f.name] = dr.gather(type(x), x, index, active)
        r = Reservoir(**out)
        return Reservoir.where(active, r, Reservoir.empty_of(dr.width(index)))

    def evaluated(self) -> Reservoir:
        dr.eval(*[getattr(self, f.name) for f in fields(self)])
        return self


def ris_candidate(w_sum, p_hat, pdf, m_init: int, u_select, valid):
    """One candidate of initial RIS (resampling.cpp selectInitial), p_hat and the source pdf
    given: w = p_hat / (M p_src); it replaces the pick when u * sum w < w. Returns (w_sum, take)."""
    w = dr.select(pdf > 0, p_hat / (float(m_init) * pdf), 0.0)
    ok = valid & (w > 0) & dr.isfinite(w)
    w_sum = dr.select(ok, w_sum + w, w_sum)
    return w_sum, ok & (u_select * w_sum < w)


def ris_W(w_sum, selected_p_hat):
    """W = sum w / p_hat(selected) of initial RIS (0 with no selection)."""
    return dr.select(selected_p_hat > 0, w_sum / selected_p_hat, 0.0)


def mis_weights(cands: list[Reservoir], member: list, p, mis: str):
    """m_i(y_i) per candidate, p[i][k] = p_hat_k(y_i) (zero where i or k is not a member)."""
    n = len(cands)
    Ms = [dr.select(member[k], cands[k].M, 0.0) for k in range(n)]
    count = mi.Float(0)
    for k in range(n):
        count += dr.select(member[k], 1.0, 0.0)
    single = count == 1.0
    if mis == "1/M":
        total = mi.Float(0)
        for k in range(n):
            total += Ms[k]
        m = [dr.select(total > 0, Ms[i] / total, 0.0) for i in range(n)]
    elif mis == "balance":
        m = []
        for i in range(n):
            denom = mi.Float(0)
            for k in range(n):
                denom += Ms[k] * p[i][k]
            m.append(dr.select(denom > 0, Ms[i] * p[i][i] / denom, 0.0))
    elif mis == "pairwise":
        kk = count - 1.0

        def b(sample, j):
            a = Ms[j] * p[sample][j]
            d = a + Ms[0] * p[sample][0]
            return dr.select(d > 0, a / d, 0.0)

        m0 = mi.Float(0)
        for j in range(1, n):
            m0 += dr.select(member[j], 1.0 - b(0, j), 0.0)
        m = [dr.select(p[0][0] > 0, m0 / kk, 0.0)] + [b(j, j) / kk for j in range(1, n)]
    else:
        raise ValueError(f"unknown MIS mode {mis!r}")
    m = [dr.select(single, 1.0 if i == 0 else 0.0, m[i]) for i in range(n)]
    return [dr.select(member[i], m[i], 0.0) for i in range(n)]


def combine(cands: list[Reservoir], member: list, p, u_select: list, mis: str, wis: bool) -> Reservoir:
    """resampleWithTargets: pick X among the members with probability w_i / sum w."""
    n = len(cands)
    width = dr.width(cands[0].W)
    m = mis_weights(cands, member, p, mis)
    total_M = mi.Float(0)
    w_sum, v_sum = mi.Float(0), mi.Float(0)
    c_sum = V3(0, 0, 0)
    selected = dr.full(mi.Int32, -1, width)
    for i in range(n):
        c = cands[i]
        total_M += dr.select(member[i], c.M, 0.0)
        w = m[i] * p[i][0] * c.W
        ok = member[i] & ~c.empty() & (w > 0) & dr.isfinite(w)
        w = dr.select(ok, w, 0.0)
        w_sum = dr.select(ok, w_sum + w, w_sum)
        v_sum = dr.select(ok, v_sum + c.vbar * w, v_sum)
        c_sum = select3(ok, c_sum + V3(c.C.x * w, c.C.y * w, c.C.z * w), c_sum)
        selected = dr.select(ok & (u_select[i] * w_sum < w), i, selected)
    out = cands[0]
    p_sel = p[0][0]
    for i in range(1, n):
        is_i = selected == i
        out = Reservoir.where(is_i, cands[i], out)
        p_sel = dr.select(is_i, p[i][0], p_sel)
    has = (selected >= 0) & (w_sum > 0)
    out = out.replace(W=w_sum / p_sel, M=total_M)
    if wis:
        inv = 1.0 / w_sum
        out = out.replace(vbar=dr.clip(v_sum / w_sum, 0.0, 1.0), C=V3(c_sum.x * inv, c_sum.y * inv, c_sum.z * inv))
    good = has & out.finite() & (out.W > 0)
    empty = Reservoir.empty_of(width).replace(M=total_M)
    return Reservoir.where(good, out, empty)
