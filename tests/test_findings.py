"""The overview's findings beyond the talk (reports/sections/findings.py) on a hand-made run."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pandas as pd

from reports.context import DEFAULT_PARAMS
from reports.sections import findings


def _wide(darkening: float) -> pd.DataFrame:
    rows = []
    for s in range(4):
        base = 0.002 * (s - 1.5)  # restir's per-seed error: shared by both methods of a seed
        rows += [
            ("colour_leak", "embree", "restir", s, base),
            ("colour_leak", "embree", "tokuyoshi2024", s, (1 + base) * (1 + darkening + 1e-4 * s) - 1),
            ("colour_leak", "vulkan", "tokuyoshi2024", s, 0.5),  # another backend: not this finding's
        ]
    w = pd.DataFrame(rows, columns=["scene", "backend", "method", "seed", "rel_mean_error"])
    return w.assign(status="ok", params=DEFAULT_PARAMS)


def test_the_run_s_own_figure_is_the_luminance_over_restir_seed_by_seed():
    """The ratio pairs by seed, so restir's own spread (+-0.3%) cancels: the interval is the
    tokuyoshi2024 spread alone (1e-4 a seed), around the planted -1%."""
    out = findings.build(SimpleNamespace(wide=_wide(-0.01)))
    entry = out["entries"][0]
    assert "MIS" in entry["title"] and "1080p-equivalent" in entry["text"]
    d = findings._luminance_over_baseline(_wide(-0.01))
    assert math.isclose(d.mean, -0.01 + 1.5e-4, rel_tol=1e-9) and d.stderr < 1e-4 and d.seeds == 4
    assert entry["run"].startswith("This run (colour_leak, embree, defaults)") and "-0.99%" in entry["run"]


def test_no_figure_without_the_pair():
    w = _wide(0.0)
    out = findings.build(SimpleNamespace(wide=w[w.method != "restir"]))
    assert out["entries"][0]["run"] is None
    assert findings.build(SimpleNamespace(wide=pd.DataFrame()))["entries"][0]["run"] is None
