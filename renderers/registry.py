"""Find renderer plugins through the `visreuse.renderers` entry-point group."""

from __future__ import annotations

from importlib.metadata import entry_points

from .base import Renderer


def renderers() -> dict[str, Renderer]:
    found = {}
    for ep in entry_points(group="visreuse.renderers"):
        cls = ep.load()
        found[ep.name] = cls()
    return dict(sorted(found.items()))


def get(name: str) -> Renderer:
    all_ = renderers()
    if name not in all_:
        raise KeyError(f"unknown backend {name!r}; backends: {', '.join(all_) or 'none installed'}")
    return all_[name]


def load_all() -> dict[str, Renderer | Exception]:
    """Every plugin, or the exception its loading raised (for listings that must not crash)."""
    found: dict = {}
    for ep in entry_points(group="visreuse.renderers"):
        try:
            found[ep.name] = ep.load()()
        except Exception as e:  # noqa: BLE001 - the error is the listing's reason
            found[ep.name] = e
    return dict(sorted(found.items()))
