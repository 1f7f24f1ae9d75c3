"""The cross-reference backend: the one every other backend's images are compared with (the spec's
`cross_reference`). Work done on one backend only, the verdicts' claims and HDR-FLIP's scores and
maps, goes to it where it ran, and to every backend where it did not."""

from __future__ import annotations

DEFAULT = "embree"


def lead_backends(cross_reference: str, backends) -> set[str]:
    """The backends the one-backend work goes to: {cross_reference} where it ran, else all."""
    backends = set(backends)
    return {cross_reference} if cross_reference in backends else backends
