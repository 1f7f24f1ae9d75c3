-- visreuse results store: the initial schema (migration step 1 in migrations.py; later steps there).
-- One SQLite file; every run appends. JSON columns hold text written by json.dumps.
CREATE TABLE runs (
    id               INTEGER PRIMARY KEY AUTOINCREMENT,
    started          TEXT NOT NULL,          -- ISO 8601 UTC
    finished         TEXT,                   -- NULL while running (or killed)
    git_revision     TEXT,
    host             TEXT,
    spec             TEXT NOT NULL,          -- JSON: the batch spec as run
    backend_versions TEXT NOT NULL,          -- JSON: backend -> version
    package_versions TEXT NOT NULL           -- JSON: distribution -> version
);
CREATE TABLE jobs (
    key             TEXT NOT NULL,           -- sha256 content hash (pipeline.batch.jobs.job_key)
    run_id          INTEGER NOT NULL REFERENCES runs(id),
    scene           TEXT NOT NULL,
    scene_hash      TEXT,
    backend         TEXT NOT NULL,
    backend_version TEXT,
    method          TEXT NOT NULL,
    params          TEXT NOT NULL,           -- JSON
    seed            INTEGER NOT NULL,
    frames          INTEGER,
    status          TEXT NOT NULL CHECK (status IN ('ok', 'failed', 'skipped')),
    reason          TEXT,
    out             TEXT,
    cached          INTEGER NOT NULL DEFAULT 0,   -- 1: the render was reused from an earlier run
    created         TEXT NOT NULL,
    PRIMARY KEY (key, run_id)
);
CREATE TABLE metrics (
    job_key TEXT NOT NULL,
    run_id  INTEGER NOT NULL REFERENCES runs(id),
    frame   INTEGER,                         -- NULL: over the whole job
    name    TEXT NOT NULL,
    value   REAL
);
CREATE INDEX metrics_job ON metrics(run_id, job_key);
CREATE TABLE timings (
    job_key TEXT NOT NULL,
    run_id  INTEGER NOT NULL REFERENCES runs(id),
    frame   INTEGER NOT NULL,
    pass    TEXT NOT NULL,
    ms      REAL,
    rays    INTEGER
);
CREATE INDEX timings_job ON timings(run_id, job_key);
