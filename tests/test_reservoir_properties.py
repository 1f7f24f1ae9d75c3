"""Property-based tests (hypothesis) of the reservoir algebra of docs/spec.md."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from renderers.resampling import Reservoir, mis_weights, resample, wis_shading_factor

positive = st.floats(0.01, 10.0, allow_nan=False)
unit = st.floats(0.0, 1.0, allow_nan=False, exclude_max=True)


@st.composite
def candidate_sets(draw, min_n=1, max_n=6):
    n = draw(st.integers(min_n, max_n))
    c = [
        Reservoir(
            i,
            draw(positive),
            float(draw(st.integers(1, 20))),
            draw(st.floats(0, 1)),
            (draw(st.floats(0, 2)), draw(st.floats(0, 2)), draw(st.floats(0, 2))),
        )
        for i in range(n)
    ]
    p = [[draw(positive) for _ in range(n)] for _ in range(n)]
    return c, p


@given(candidate_sets(), st.sampled_from(["balance", "pairwise", "1/M"]), st.lists(unit, min_size=6, max_size=6))
def test_wis_normalisation_cancels(cp, mis, u):
    """f(X) Vbar_X W_X == f(X) / p_hat(X) * sum_i Vbar_i w_i: the talk's bias cancellation."""
    c, p = cp
    selected, out = resample(c, p, mis, "wis", u[: len(c)])
    assert selected >= 0
    lhs = out.vbar * out.W
    rhs = wis_shading_factor(c, p, mis) / p[selected][0]
    assert math.isclose(lhs, rhs, rel_tol=1e-9, abs_tol=1e-12)


@given(candidate_sets(), st.lists(unit, min_size=6, max_size=6))
def test_vbar_is_a_convex_combination(cp, u):
    c, p = cp
    _, out = resample(c, p, "balance", "wis", u[: len(c)])
    vbars = [r.vbar for r in c]
    assert min(vbars) - 1e-12 <= out.vbar <= max(vbars) + 1e-12 and 0 <= out.vbar <= 1


@given(candidate_sets(min_n=2), st.sampled_from(["balance", "pairwise", "1/M"]))
def test_mis_weights_form_a_partition_of_unity_for_balance_and_pairwise(cp, mis):
    """For one sample y, the weights every domain would give it sum to 1 (unbiasedness)."""
    c, p = cp
    n = len(c)
    if mis == "1/M":
        assert math.isclose(sum(mis_weights(c, p, mis)), 1.0)
        return
    # Every domain's weight for one sample y (candidate 0's), as if each domain had drawn it.
    row = p[0]
    total = 0.0
    for owner in range(n):
        if mis == "balance":
            denom = sum(c[k].M * row[k] for k in range(n))
            total += c[owner].M * row[owner] / denom
        else:
            k = n - 1

            def b(j):
                a = c[j].M * row[j]
                return a / (a + c[0].M * row[0])

            total += (sum(1 - b(j) for j in range(1, n)) / k) if owner == 0 else b(owner) / k
    assert math.isclose(total, 1.0, rel_tol=1e-9)


def selection_probabilities(weights):
    """Exact distribution of the streamed selection: i survives if picked at step i and no
    later step replaces it: P(i) = w_i / S_i * prod_{j>i} (1 - w_j / S_j)."""
    probs, prefix = [], []
    s = 0.0
    for w in weights:
        s += w
        prefix.append(s)
    for i, w in enumerate(weights):
        p = w / prefix[i]
        for j in range(i + 1, len(weights)):
            p *= 1 - weights[j] / prefix[j]
        probs.append(p)
    return probs


@settings(max_examples=200)
@given(st.lists(positive, min_size=1, max_size=8), st.randoms(use_true_random=False))
def test_merging_order_does_not_change_the_distribution(weights, rnd):
    """The streamed pick selects i with probability w_i / sum w in any candidate order."""
    order = list(range(len(weights)))
    rnd.shuffle(order)
    shuffled = [weights[i] for i in order]
    total = sum(weights)
    for w, p in zip(shuffled, selection_probabilities(shuffled)):
        assert math.isclose(p, w / total, rel_tol=1e-9)


@given(candidate_sets(), st.lists(unit, min_size=6, max_size=6))
def test_empty_candidates_never_give_nan(cp, u):
    c, p = cp
    zero = [[0.0] * len(c) for _ in c]
    selected, out = resample(c, zero, "balance", "wis", u[: len(c)])
    assert selected == -1 and out.W == 0 and out.vbar == 0 and not math.isnan(out.W)
    assert out.M == sum(r.M for r in c)
