"""The reservoir algebra of docs/spec.md in plain scalar Python: the readable statement of what
renderers/embree/src/resampling.cpp (and each other backend) computes. It generates and checks
the shared test vectors (tests/vectors/), and the property tests run on it.

Targets are given, not evaluated: p[i][k] = p_hat_k(y_i), candidate i's sample under candidate
k's target (k = 0 is the current pixel's). Random numbers are given: one selection uniform per
candidate. Float32 rounding is not modelled; the vectors' tolerances allow for it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace


@dataclass
class Reservoir:
    sample: int = -1  # an opaque sample id (the light sample); -1: empty
    W: float = 0.0
    M: float = 0.0
    vbar: float = 0.0
    C: tuple = (0.0, 0.0, 0.0)
    age: int = 0

    @property
    def empty(self) -> bool:
        return self.sample < 0 or not self.W > 0


@dataclass
class InitialResult:
    selected: int
    weight_sum: float
    W: float


def select_initial(p_hat: list[float], p_src: list[float], u_select: list[float]) -> InitialResult:
    """Initial RIS: w_j = p_hat_j / (M p_src_j); candidate j replaces the pick when
    u_j * sum_{k<=j} w_k < w_j; W = sum w / p_hat(selected)."""
    m = len(p_hat)
    total, selected = 0.0, -1
    for j in range(m):
        w = p_hat[j] / (m * p_src[j]) if p_src[j] > 0 else 0.0
        if not (w > 0 and math.isfinite(w)):
            continue
        total += w
        if u_select[j] * total < w:
            selected = j
    W = total / p_hat[selected] if selected >= 0 else 0.0
    return InitialResult(selected, total, W)


def mis_weights(c: list[Reservoir], p: list[list[float]], mis: str) -> list[float]:
    n = len(c)
    if n == 1:
        return [1.0]
    if mis == "1/M":
        total = sum(r.M for r in c)
        return [r.M / total if total > 0 else 0.0 for r in c]
    if mis == "balance":
        out = []
        for i in range(n):
            denom = sum(c[k].M * p[i][k] for k in range(n))
            out.append(c[i].M * p[i][i] / denom if denom > 0 else 0.0)
        return out
    if mis == "pairwise":
        k = n - 1

        def b(sample, j):
            a = c[j].M * p[sample][j]
            d = a + c[0].M * p[sample][0]
            return a / d if d > 0 else 0.0

        m0 = sum(1 - b(0, j) for j in range(1, n)) / k if p[0][0] > 0 else 0.0
        return [m0] + [b(j, j) / k for j in range(1, n)]
    raise ValueError(f"unknown MIS mode {mis!r}")


def resample(
    c: list[Reservoir], p: list[list[float]], mis: str, combine: str, u_select: list[float]
) -> tuple[int, Reservoir]:
    """Combine candidates (0 canonical). combine: 'wis' (Tokuyoshi's weighted average of
    visibility) or 'selected' (the selected candidate's value). Returns (selected, reservoir)."""
    m = mis_weights(c, p, mis)
    total_M = sum(r.M for r in c)
    w_sum, v_sum, c_sum, selected = 0.0, 0.0, [0.0, 0.0, 0.0], -1
    for i, r in enumerate(c):
        if r.empty:
            continue
        w = m[i] * p[i][0] * r.W
        if not (w > 0 and math.isfinite(w)):
            continue
        w_sum += w
        v_sum += r.vbar * w
        c_sum = [a + b * w for a, b in zip(c_sum, r.C)]
        if u_select[i] * w_sum < w:
            selected = i
    if selected < 0:
        return -1, Reservoir(M=total_M)  # 0/0: an empty reservoir, never NaN
    s = c[selected]
    out = replace(s, W=w_sum / p[selected][0], M=total_M)
    if combine == "wis":
        out.vbar = min(max(v_sum / w_sum, 0.0), 1.0)
        out.C = tuple(x / w_sum for x in c_sum)
    return selected, out


def wis_shading_factor(c: list[Reservoir], p: list[list[float]], mis: str) -> float:
    """sum_i Vbar_i w_i: what f(X)/p_hat(X) multiplies in the talk's bias-cancellation identity."""
    m = mis_weights(c, p, mis)
    return sum(m[i] * p[i][0] * r.W * r.vbar for i, r in enumerate(c) if not r.empty)
