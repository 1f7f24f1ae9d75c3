"""The SQLite results store: migrations and round trips."""

import sqlite3

import pytest

from pipeline.store import Store
from pipeline.store.migrations import MIGRATIONS, current_version, migrate


def test_fresh_store_is_at_latest_version(tmp_path):
    with Store(tmp_path / "s.sqlite") as s:
        assert s.version == len(MIGRATIONS)
        tables = {r[0] for r in s.conn.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        assert {"runs", "jobs", "metrics", "timings", "schema_version", "problems", "scenes"} <= tables


def test_migrations_apply_in_order_and_only_once(tmp_path):
    conn = sqlite3.connect(tmp_path / "m.sqlite")
    assert migrate(conn, MIGRATIONS[:1]) == 1  # an old store
    conn.execute("INSERT INTO runs (started, spec, backend_versions, package_versions) VALUES ('t', '{}', '{}', '{}')")
    conn.commit()
    extra = MIGRATIONS + ["ALTER TABLE runs ADD COLUMN note TEXT;"]
    assert migrate(conn, extra) == len(extra)  # upgraded, data kept
    assert migrate(conn, extra) == len(extra)  # idempotent
    assert conn.execute("SELECT COUNT(*), MAX(note) FROM runs").fetchone() == (1, None)
    assert [r[0] for r in conn.execute("SELECT version FROM schema_version")] == list(range(1, len(extra) + 1))


def test_failed_migration_keeps_previous_version(tmp_path):
    conn = sqlite3.connect(tmp_path / "f.sqlite")
    with pytest.raises(sqlite3.Error):
        migrate(conn, MIGRATIONS + ["CREATE TABLE t (a); INSERT INTO nope VALUES (1);"])
    assert current_version(conn) == len(MIGRATIONS)
    assert conn.execute("SELECT name FROM sqlite_master WHERE name='t'").fetchone() is None


def test_newer_store_is_refused(tmp_path):
    conn = sqlite3.connect(tmp_path / "n.sqlite")
    migrate(conn, MIGRATIONS + ["SELECT 1;"])
    with pytest.raises(RuntimeError, match="newer"):
        migrate(conn)


def test_round_trip(tmp_path):
    path = tmp_path / "r.sqlite"
    with Store(path) as s:
        run = s.start_run({"seeds": [0]}, {"embree": "1.0"}, {"numpy": "2"}, "abc", "host")
        s.record_job(
            run,
            "k1",
            scene="box",
            backend="embree",
            method="restir",
            params={"m_init": 8},
            seed=0,
            frames=2,
            status="ok",
            out="/o",
            scene_hash="h",
            backend_version="1.0",
        )
        s.record_job(
            run,
            "k2",
            scene="box",
            backend="embree",
            method="wyman2021",
            params={},
            seed=0,
            frames=2,
            status="failed",
            reason="boom",
        )
        s.record_metrics(run, "k1", {"rmspe": 0.5, "flip": float("nan")})
        s.record_metrics(run, "k1", {"rmspe": 0.25}, frame=1)
        s.record_metrics(run, "k1", {"rmspe": 0.4})  # a rewrite replaces, not duplicates
        s.record_timings(
            run, "k1", {"timings": [{"frame": 0, "ms": {"trace": 1.5, "total": 2.0}, "rays": {"trace": 100}}]}
        )
        s.record_problem(run, "scene x: bad")
        s.finish_run(run)
    with Store(path) as s:
        assert s.latest_run() == run
        info = s.run(run)
        assert info["spec"] == {"seeds": [0]} and info["backend_versions"] == {"embree": "1.0"}
        assert info["finished"] is not None
        jobs = s.jobs(run)
        assert list(jobs.status) == ["ok", "failed"] and jobs.reason.iloc[1] == "boom"
        wide = s.metrics_wide(run)
        assert wide.loc[0, "rmspe"] == 0.4 and "flip" not in wide or wide["flip"].isna().all()
        per_frame = s.metrics(run, whole_job=False)
        assert set(zip(per_frame.frame.fillna(-1), per_frame.value.fillna(-1))) >= {(1.0, 0.25)}
        t = s.timings(run)
        assert set(zip(t["pass"], t.ms, t.rays)) == {("trace", 1.5, 100), ("total", 2.0, 100)}
        assert s.problems(run) == ["scene x: bad"]
        h = s.history(["rmspe"])
        assert list(h.value) == [0.4]
        assert s.frame("SELECT COUNT(*) AS n FROM jobs").n[0] == 2
