"""The shared resampling test vectors: the readable Python algebra and the C++ (Embree), GLSL
(Vulkan) and Dr.Jit (Mitsuba) backends compute the same W, M, Vbar, C and selected candidate for
the same targets and random numbers."""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import pytest
from render_helpers import embree, require

from renderers.resampling import Reservoir, resample, select_initial

VECTORS = Path(__file__).parent / "vectors" / "resampling.json"


def load():
    return json.loads(VECTORS.read_text())["cases"]


def close(a, b, rel=2e-5, abs_=1e-6):
    return math.isclose(a, b, rel_tol=rel, abs_tol=abs_)


def test_hand_cases_hold_their_hand_computed_values():
    cases = {c["why"]: c["expected"] for c in load() if c["kind"] == "resample"}
    two = next(v for k, v in cases.items() if k.startswith("two equal"))
    # w = 1/2 * 1 * 2 each: W = (1 + 1) / p_hat(y0) = 2, Vbar = (1 * 1 + 0 * 1) / 2.
    assert two["selected"] == 0 and two["W"] == 2.0 and two["vbar"] == 0.5 and two["M"] == 2
    empty = next(v for k, v in cases.items() if k.startswith("0/0"))
    assert empty["selected"] == -1 and empty["W"] == 0 and empty["M"] == 5 and empty["vbar"] == 0
    wyman = next(v for k, v in cases.items() if k.startswith("wyman2021"))
    assert wyman["selected"] == 1 and wyman["vbar"] == 0.0


def test_python_algebra_reproduces_the_vectors():
    for c in load():
        if c["kind"] == "initial":
            r = select_initial(c["p_hat"], c["p_src"], c["random"])
            assert r.selected == c["expected"]["selected"] and close(r.W, c["expected"]["W"])
            continue
        cands = [Reservoir(**{**k, "C": tuple(k["C"])}) for k in c["candidates"]]
        selected, out = resample(cands, c["targets"], c["mis"], c["combine"], c["random"])
        assert selected == c["expected"]["selected"], c["why"]
        assert close(out.W, c["expected"]["W"]) and close(out.vbar, c["expected"]["vbar"])


def assert_computes_the_vectors(got: list) -> None:
    """A backend's results against the expected ones (float32 arithmetic: the tolerance of close)."""
    cases = load()
    assert len(got) == len(cases)
    for c, g in zip(cases, got):
        e = c["expected"]
        assert g["selected"] == e["selected"], c["why"]
        assert close(g["W"], e["W"]), (c["why"], g["W"], e["W"])
        if c["kind"] == "resample":
            assert g["M"] == pytest.approx(e["M"])
            assert close(g["vbar"], e["vbar"]), c["why"]
            assert all(close(a, b) for a, b in zip(g["C"], e["C"])), c["why"]
            assert 0.0 <= g["vbar"] <= 1.0


def run_json(exe: Path) -> list:
    return json.loads(subprocess.run([str(exe), str(VECTORS)], capture_output=True, text=True, check=True).stdout)


def test_cpp_backend_computes_the_vectors():
    assert_computes_the_vectors(run_json(embree().binary().with_name("visreuse-embree-vectors")))


def test_glsl_backend_computes_the_vectors():
    """shaders/vectors.comp through restir_common.glsl's risCandidate / combineWithTargets, on the
    Vulkan backend's device (lavapipe without a GPU)."""
    assert_computes_the_vectors(run_json(require("vulkan").binary().with_name("visreuse-vulkan-vectors")))


def test_drjit_backend_computes_the_vectors():
    """renderers/mitsuba/reservoirs.py's combine / ris_candidate, one case per lane."""
    require("mitsuba")
    from renderers.mitsuba.vectors import run_vectors

    assert_computes_the_vectors(run_vectors(load()))
