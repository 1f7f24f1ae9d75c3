"""The results store: one SQLite file (default results/visreuse.sqlite). See store.py."""

import sqlite3

from .migrations import SchemaError
from .store import DEFAULT_PATH, Store

# What opening or writing a store can raise: SQLite's own errors (not a database, locked, disk
# full) and a schema this visreuse cannot use. Commands catch these and exit 1 naming the store.
STORE_ERRORS = (sqlite3.Error, SchemaError)

__all__ = ["DEFAULT_PATH", "STORE_ERRORS", "SchemaError", "Store"]
