"""Time `visreuse run` from an empty --out and split its wall time into render time (the sum of
every job's render.json frame timings) and overhead, per backend.

    .venv/bin/python bench/batch_overhead.py [--spec bench/batch_spec.toml] [--tree DIR] [--rounds N]

--tree runs another checkout's pipeline (e.g. an export of the commit before a change) on the
same spec, so before/after figures come from the same machine; with several trees the rounds
interleave (A B A B ...). Prints one JSON line per run, with the run's phase timings from its
store (pipeline/batch/phases.py: plan, render and its split, score, stage two, manifest, report)
where the tree records them."""

from __future__ import annotations

import argparse
import json
import os
import sqlite3
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent


def render_seconds(out: Path) -> dict:
    """Sum of frame ms of every job's render.json, by backend and kind (reference / method)."""
    sums: dict[str, float] = {}
    jobs: dict[str, int] = {}
    for record_path in out.glob("jobs/*/render.json"):
        record = json.loads(record_path.read_text())
        kind = "reference" if record.get("method") == "reference" else "method"
        key = f"{record.get('backend')}.{kind}"
        sums[key] = sums.get(key, 0.0) + sum(t["ms"]["total"] for t in record["timings"]) / 1000
        jobs[key] = jobs.get(key, 0) + 1
    return {"render_s": sums, "jobs": jobs}


def phases(store: Path) -> dict:
    """The run's phase timings (pipeline/batch/phases.py), where the tree records them."""
    try:
        with sqlite3.connect(store) as conn:
            return dict(conn.execute("SELECT phase, seconds FROM run_phases ORDER BY rowid"))
    except sqlite3.Error:  # a tree from before the phases
        return {}


def run_once(tree: Path, spec: Path) -> dict:
    with tempfile.TemporaryDirectory(prefix="visreuse-batch-bench-") as tmp:
        out = Path(tmp)
        env = {**os.environ, "PYTHONPATH": str(tree)}
        cmd = [
            sys.executable,
            "-m",
            "pipeline.cli",
            "run",
            str(spec),
            "--store",
            str(out / "s.sqlite"),
            "--out",
            str(out),
            "--no-progress",
        ]
        start = time.perf_counter()
        p = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True)
        wall = time.perf_counter() - start
        row = {
            "tree": str(tree),
            "rc": p.returncode,
            "wall_s": wall,
            "load": os.getloadavg()[0],
            "summary": next((line for line in p.stderr.splitlines()[::-1] if " ok (" in line), ""),
            **render_seconds(out),
            "phases": phases(out / "s.sqlite"),
        }
        total = sum(row["render_s"].values())
        row["render_total_s"] = total
        row["render_share"] = total / wall
        row["overhead_share"] = 1 - total / wall
        return row


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spec", default=str(HERE / "bench" / "batch_spec.toml"))
    ap.add_argument("--tree", action="append", help="checkout to run (repeatable; default: this one)")
    ap.add_argument("--rounds", type=int, default=1)
    args = ap.parse_args()
    trees = [Path(t).resolve() for t in (args.tree or [str(HERE)])]
    for _ in range(args.rounds):
        for tree in trees:
            print(json.dumps(run_once(tree, Path(args.spec).resolve())), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
