"""The results store: one SQLite file (default results/visreuse.sqlite). See store.py."""

from .store import DEFAULT_PATH, Store

__all__ = ["DEFAULT_PATH", "Store"]
