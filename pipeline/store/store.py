"""Write runs, jobs, metrics and timings as they happen; read them back as pandas frames.

Every write commits at once, so a killed batch keeps everything finished before the kill.
"""

from __future__ import annotations

import json
import math
import sqlite3
from datetime import UTC, datetime
from pathlib import Path

import pandas as pd

from .migrations import SchemaError, check_schema, migrate

DEFAULT_PATH = Path("results/visreuse.sqlite")


def now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def _real(value) -> float | None:
    # SQLite has no NaN (it stores NULL); keep the row so "not computable" stays visible.
    try:
        value = float(value)
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


class Store:
    def __init__(self, path: str | Path = DEFAULT_PATH):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.conn = sqlite3.connect(str(self.path), timeout=30)
        # WAL: readers (`visreuse serve`, a report) never wait for a batch that is writing, and
        # the batch never waits for them. The mode is stored in the file, so old stores convert.
        self.conn.execute("PRAGMA journal_mode = WAL")
        # In WAL mode NORMAL loses no commit when the process is killed (only a power cut can
        # roll back the last ones), and a commit costs ~0.1 ms instead of an fsync's ~1.5 ms:
        # a batch commits ~10 times a job.
        self.conn.execute("PRAGMA synchronous = NORMAL")
        self.conn.execute("PRAGMA foreign_keys = ON")
        try:
            self.version = migrate(self.conn)
            check_schema(self.conn)
        except SchemaError as e:
            self.conn.close()
            raise SchemaError(f"{self.path}: {e}") from None

    def close(self) -> None:
        self.conn.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- writes --------------------------------------------------------------------------
    def start_run(
        self,
        spec: dict,
        backend_versions: dict,
        package_versions: dict,
        git_revision: str | None = None,
        host: str | None = None,
    ) -> int:
        with self.conn:
            cur = self.conn.execute(
                "INSERT INTO runs (started, git_revision, host, spec, backend_versions, package_versions)"
                " VALUES (?, ?, ?, ?, ?, ?)",
                (
                    now(),
                    git_revision,
                    host,
                    json.dumps(spec, sort_keys=True, default=str),
                    json.dumps(backend_versions, sort_keys=True),
                    json.dumps(package_versions, sort_keys=True),
                ),
            )
        assert cur.lastrowid is not None  # an INSERT sets it
        return cur.lastrowid

    def finish_run(self, run_id: int) -> None:
        with self.conn:
            self.conn.execute("UPDATE runs SET finished = ? WHERE id = ?", (now(), run_id))

    def record_job(
        self,
        run_id: int,
        key: str,
        *,
        scene: str,
        backend: str,
        method: str,
        params: dict,
        seed: int,
        frames: int | None,
        status: str,
        reason: str = "",
        out: str | None = None,
        scene_hash: str | None = None,
        backend_version: str | None = None,
        cached: bool = False,
    ) -> None:
        with self.conn:
            self.conn.execute(
                "INSERT OR REPLACE INTO jobs (key, run_id, scene, scene_hash, backend, backend_version,"
                " method, params, seed, frames, status, reason, out, cached, created)"
                " VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (
                    key,
                    run_id,
                    scene,
                    scene_hash,
                    backend,
                    backend_version,
                    method,
                    json.dumps(params, sort_keys=True),
                    seed,
                    frames,
                    status,
                    reason or None,
                    out,
                    int(cached),
                    now(),
                ),
            )

    def record_metrics(self, run_id: int, job_key: str, values: dict[str, float], frame: int | None = None) -> None:
        self.record_metric_rows(run_id, job_key, [(values, frame)])

    def record_metric_rows(self, run_id: int, job_key: str, rows: list[tuple[dict[str, float], int | None]]) -> None:
        """record_metrics of several (values, frame) of one job in one transaction (one commit)."""
        with self.conn:
            for values, frame in rows:
                self.conn.execute(
                    "DELETE FROM metrics WHERE run_id = ? AND job_key = ? AND frame IS ? AND name IN ({})".format(
                        ",".join("?" * len(values))
                    ),
                    (run_id, job_key, frame, *values),
                )
                self.conn.executemany(
                    "INSERT INTO metrics (job_key, run_id, frame, name, value) VALUES (?, ?, ?, ?, ?)",
                    [(job_key, run_id, frame, name, _real(v)) for name, v in values.items()],
                )

    def record_timings(self, run_id: int, job_key: str, record: dict) -> None:
        """The per-frame, per-pass rows of a render.json's `timings`."""
        rows = []
        for t in record.get("timings", []):
            rays = t.get("rays", {})
            for p, ms in t.get("ms", {}).items():
                total = sum(rays.values()) if p == "total" else rays.get(p)
                rows.append((job_key, run_id, int(t["frame"]), p, _real(ms), None if total is None else int(total)))
        with self.conn:
            self.conn.execute("DELETE FROM timings WHERE run_id = ? AND job_key = ?", (run_id, job_key))
            self.conn.executemany("INSERT INTO timings VALUES (?, ?, ?, ?, ?, ?)", rows)

    def record_scene(
        self, run_id: int, name: str, path: str, scene_hash: str, animated: bool, plan: dict, plan_text: str
    ) -> None:
        with self.conn:
            self.conn.execute(
                "INSERT OR REPLACE INTO scenes VALUES (?, ?, ?, ?, ?, ?, ?)",
                (run_id, name, path, scene_hash, int(animated), json.dumps(plan, default=str), plan_text),
            )

    def scenes(self, run_id: int) -> pd.DataFrame:
        df = self.frame("SELECT * FROM scenes WHERE run_id = ? ORDER BY name", (run_id,))
        df["plan"] = [json.loads(p) if p else {} for p in df.plan]
        return df

    def set_manifest(self, run_id: int, path: str | Path) -> None:
        with self.conn:
            self.conn.execute("UPDATE runs SET manifest = ? WHERE id = ?", (str(path), run_id))

    def record_regressions(self, run_id: int, baseline_run_id: int | None, rows: list[dict]) -> None:
        """rows: dicts with kind, message and optionally job_key, scene, backend, method, params,
        seed, metric, before, after, threshold (pipeline.batch.nightly.Regression.to_row)."""
        cols = (
            "job_key",
            "scene",
            "backend",
            "method",
            "params",
            "seed",
            "kind",
            "metric",
            "before",
            "after",
            "threshold",
            "message",
        )
        with self.conn:
            self.conn.execute("DELETE FROM regressions WHERE run_id = ?", (run_id,))
            self.conn.executemany(
                f"INSERT INTO regressions (run_id, baseline_run_id, {', '.join(cols)})"
                f" VALUES (?, ?, {', '.join('?' * len(cols))})",
                [
                    (
                        run_id,
                        baseline_run_id,
                        *[_real(r.get(c)) if c in ("before", "after", "threshold") else r.get(c) for c in cols],
                    )
                    for r in rows
                ],
            )

    def regressions(self, run_id: int) -> pd.DataFrame:
        return self.frame(
            "SELECT * FROM regressions WHERE run_id = ? ORDER BY kind, scene, backend, method, seed", (run_id,)
        )

    def record_phases(self, run_id: int, seconds: dict[str, float]) -> None:
        """Where the run's wall time went (pipeline/batch/phases.py); a phase given again replaces."""
        with self.conn:
            self.conn.executemany(
                "INSERT OR REPLACE INTO run_phases VALUES (?, ?, ?)",
                [(run_id, phase, _real(s)) for phase, s in seconds.items()],
            )

    def phases(self, run_id: int) -> dict[str, float]:
        rows = self.conn.execute("SELECT phase, seconds FROM run_phases WHERE run_id = ? ORDER BY rowid", (run_id,))
        return {phase: s for phase, s in rows}

    def record_problem(self, run_id: int, message: str) -> None:
        with self.conn:
            self.conn.execute("INSERT INTO problems VALUES (?, ?)", (run_id, message))

    # -- reads ---------------------------------------------------------------------------
    def frame(self, sql: str, params: tuple | dict = ()) -> pd.DataFrame:
        return pd.read_sql_query(sql, self.conn, params=params)

    def runs(self) -> pd.DataFrame:
        return self.frame("SELECT * FROM runs ORDER BY id")

    def latest_run(self) -> int | None:
        row = self.conn.execute("SELECT MAX(id) FROM runs").fetchone()
        return row[0]

    def run(self, run_id: int) -> dict:
        row = self.frame("SELECT * FROM runs WHERE id = ?", (run_id,))
        if row.empty:
            raise KeyError(f"no run {run_id} in {self.path}")
        out = row.iloc[0].to_dict()
        for k in ("spec", "backend_versions", "package_versions"):
            out[k] = json.loads(out[k])
        return out

    def jobs(self, run_id: int) -> pd.DataFrame:
        return self.frame("SELECT * FROM jobs WHERE run_id = ? ORDER BY scene, backend, method, seed", (run_id,))

    def metrics(self, run_id: int, whole_job: bool = True) -> pd.DataFrame:
        """Long form joined with the job columns; whole_job: only the frame-NULL rows."""
        where = "AND m.frame IS NULL" if whole_job else ""
        return self.frame(
            "SELECT j.scene, j.backend, j.method, j.params, j.seed, m.job_key, m.frame, m.name, m.value"
            " FROM metrics m JOIN jobs j ON j.key = m.job_key AND j.run_id = m.run_id"
            f" WHERE m.run_id = ? {where}",
            (run_id,),
        )

    def metrics_wide(self, run_id: int) -> pd.DataFrame:
        """One row per job (whole-job metrics as columns)."""
        long = self.metrics(run_id)
        if long.empty:
            return long
        return long.pivot_table(
            index=["job_key", "scene", "backend", "method", "params", "seed"],
            columns="name",
            values="value",
            aggfunc="first",
        ).reset_index()

    def problems(self, run_id: int) -> list[str]:
        return [r[0] for r in self.conn.execute("SELECT message FROM problems WHERE run_id = ?", (run_id,))]

    def timings(self, run_id: int) -> pd.DataFrame:
        return self.frame("SELECT * FROM timings WHERE run_id = ?", (run_id,))

    def history(self, names: list[str]) -> pd.DataFrame:
        """Whole-job metrics across every run (trends): run, started, scene, backend, method, name, value."""
        marks = ",".join("?" * len(names))
        return self.frame(
            "SELECT r.id AS run_id, r.started, r.git_revision, j.scene, j.backend, j.method, j.params,"
            " m.name, AVG(m.value) AS value FROM metrics m"
            " JOIN jobs j ON j.key = m.job_key AND j.run_id = m.run_id JOIN runs r ON r.id = m.run_id"
            f" WHERE m.frame IS NULL AND m.name IN ({marks})"
            " GROUP BY r.id, j.scene, j.backend, j.method, j.params, m.name ORDER BY r.id",
            tuple(names),
        )
