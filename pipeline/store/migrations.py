"""Schema migrations of the results store: step i (1-based) takes the schema from version
i - 1 to i. Append new steps; never edit a released one (old stores replay them in order)."""

from __future__ import annotations

import sqlite3
from pathlib import Path

SCHEMA = Path(__file__).with_name("schema.sql")

MIGRATIONS: list[str] = [
    SCHEMA.read_text(),  # 1: the initial schema (schema.sql)
    # 2: batch-level problems (a scene that would not load, metrics that could not be computed)
    "CREATE TABLE problems (run_id INTEGER NOT NULL REFERENCES runs(id), message TEXT NOT NULL);",
    # 3: the scenes of a run with their effect plan, so a report can be rebuilt from the store alone
    "CREATE TABLE scenes (run_id INTEGER NOT NULL REFERENCES runs(id), name TEXT NOT NULL, path TEXT,"
    " scene_hash TEXT, animated INTEGER, plan TEXT, plan_text TEXT, PRIMARY KEY (run_id, name));",
    # 4: where the run's reproducibility manifest is (pipeline/batch/manifest.py)
    "ALTER TABLE runs ADD COLUMN manifest TEXT;",
    # 5: what a nightly found against its baseline run (pipeline/batch/nightly.py)
    "CREATE TABLE regressions (run_id INTEGER NOT NULL REFERENCES runs(id), baseline_run_id INTEGER,"
    " job_key TEXT, scene TEXT, backend TEXT, method TEXT, params TEXT, seed INTEGER,"
    " kind TEXT NOT NULL, metric TEXT, before REAL, after REAL, message TEXT NOT NULL);",
    # 6: where a run's wall time went, one row a phase (pipeline/batch/phases.py)
    "CREATE TABLE run_phases (run_id INTEGER NOT NULL REFERENCES runs(id), phase TEXT NOT NULL,"
    " seconds REAL, PRIMARY KEY (run_id, phase));",
    # 7: the bound a regression crossed (a relative rise, or the cross-backend margin): its triage card
    "ALTER TABLE regressions ADD COLUMN threshold REAL;",
]
# What the steps above make: table -> the columns code reads. `check_schema` holds a store to it,
# so a file that is some other SQLite database, or a store edited by hand, is refused by name
# when it is opened, before a batch renders anything into it.
TABLES = {
    "runs": {"id", "started", "finished", "git_revision", "host", "spec", "backend_versions", "package_versions"},
    "jobs": {"key", "run_id", "scene", "backend", "method", "params", "seed", "status", "reason", "out"},
    "metrics": {"job_key", "run_id", "frame", "name", "value"},
    "timings": {"job_key", "run_id", "frame", "pass", "ms", "rays"},
    "problems": {"run_id", "message"},
    "scenes": {"run_id", "name", "plan", "plan_text"},
    "regressions": {"run_id", "baseline_run_id", "job_key", "kind", "metric", "before", "after", "threshold"},
    "run_phases": {"run_id", "phase", "seconds"},
}


class SchemaError(RuntimeError):
    """The store's schema is not one this visreuse can use (newer, or tables or columns missing)."""


def current_version(conn: sqlite3.Connection) -> int:
    conn.execute("CREATE TABLE IF NOT EXISTS schema_version (version INTEGER NOT NULL)")
    row = conn.execute("SELECT MAX(version) FROM schema_version").fetchone()
    return row[0] or 0


def migrate(conn: sqlite3.Connection, steps: list[str] | None = None) -> int:
    """Apply the steps after the store's version, each in its own transaction; returns the version."""
    steps = MIGRATIONS if steps is None else steps
    version = current_version(conn)
    if version > len(steps):
        raise SchemaError(
            f"results store has schema version {version}, newer than this "
            f"visreuse knows ({len(steps)}); upgrade visreuse"
        )
    for number, sql in enumerate(steps[version:], start=version + 1):
        with conn:  # one transaction per step: a failed step leaves the previous version
            conn.executescript(f"BEGIN; {sql}; INSERT INTO schema_version VALUES ({number}); COMMIT;")
    return current_version(conn)


def check_schema(conn: sqlite3.Connection, tables: dict[str, set[str]] | None = None) -> None:
    """Raise SchemaError naming every table or column the store lacks."""
    tables = TABLES if tables is None else tables
    missing = []
    for table, columns in tables.items():
        have = {row[1] for row in conn.execute(f"PRAGMA table_info({table})")}
        if not have:
            missing.append(f"table {table}")
        else:
            missing += [f"column {table}.{c}" for c in sorted(columns - have)]
    if missing:
        raise SchemaError(f"results store schema is missing {'; '.join(missing)}")
