"""A night's regressions as the person on call reads them: one card per (scene, backend, method),
however many seeds and kinds it holds, the cards in severity order, each with an anchor that a
JUnit failure (junit.py) and a terminal line can name. The report draws the cards
(reports/sections/triage.py); this module only groups and orders, so it needs no report.

Severity: a failed job first (nothing to look at tonight), then metrics that could not be
computed or turned NaN, then a backend that disagrees with the cross-reference (a wrong image),
then RMSPE (a noisier one), then time; within a kind the larger change first, and a card ranks
by its most severe regression.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, fields

from .nightly import Regression

SEVERITY = ("job_failed", "metrics_failed", "nan", "cross_backend", "rmspe", "ms_frame")
RUN_ANCHOR = "triage-run"  # regressions and problems that belong to no (scene, backend, method)


def anchor(scene: str | None, backend: str | None, method: str | None) -> str:
    """The card's HTML id: letters, digits, '-', '_' and '.' only (a '+' in a method id becomes '_')."""
    if scene is None:
        return RUN_ANCHOR
    return "triage-" + "-".join(re.sub(r"[^A-Za-z0-9_.]+", "_", str(p)) for p in (scene, backend, method))


def magnitude(r: Regression) -> float:
    """How far it moved: the relative change (rmspe, ms_frame), the difference itself
    (cross_backend: a fraction of the mean); inf where there is no number (a failure)."""
    if r.after is None or not math.isfinite(r.after):
        return math.inf
    if r.kind == "cross_backend" or not r.before:
        return abs(r.after - (r.before or 0.0))
    return abs(r.after - r.before) / abs(r.before)


def rank(r: Regression) -> tuple[int, float]:
    """Sort key: the kind's place in SEVERITY, then the larger change first."""
    place = SEVERITY.index(r.kind) if r.kind in SEVERITY else len(SEVERITY)
    return (place, -magnitude(r))


@dataclass
class Group:
    scene: str | None
    backend: str | None
    method: str | None
    regressions: list[Regression] = field(default_factory=list)  # most severe first

    @property
    def anchor(self) -> str:
        return anchor(self.scene, self.backend, self.method)

    @property
    def worst(self) -> Regression:
        return self.regressions[0]

    @property
    def seeds(self) -> list[int]:
        return sorted({r.seed for r in self.regressions if r.seed is not None})

    @property
    def kinds(self) -> list[str]:
        """Its kinds, most severe first, each once."""
        return list(dict.fromkeys(r.kind for r in self.regressions))


def groups(regressions: list[Regression]) -> list[Group]:
    """One Group per (scene, backend, method), in severity order (run-level ones last)."""
    by: dict[tuple, Group] = {}
    for r in regressions:
        key = (r.scene, r.backend, r.method)
        by.setdefault(key, Group(*key)).regressions.append(r)
    for g in by.values():
        g.regressions.sort(key=rank)
    return sorted(by.values(), key=lambda g: (g.scene is None, rank(g.worst), g.anchor))


def from_rows(rows) -> list[Regression]:
    """Regressions from the store's rows (Store.regressions: a DataFrame), NULLs as None."""
    names = [f.name for f in fields(Regression)]

    def value(v):
        return None if v is None or (isinstance(v, float) and math.isnan(v)) else v

    out = []
    for row in rows.to_dict("records"):
        r = Regression(**{n: value(row.get(n)) for n in names})
        r.seed = None if r.seed is None else int(r.seed)
        out.append(r)
    return out
