"""`visreuse run [SPEC]`: render a batch, score it, write the report; prints the report path last."""

from __future__ import annotations

import json
import logging
import sqlite3
import sys
import time
from pathlib import Path
from typing import Any

from pipeline.batch.lock import ResultsFolderBusy

log = logging.getLogger(__name__)


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "run",
        help="run a batch evaluation and write its HTML report",
        description="Render every job of a batch spec (default: every bundled "
        "scene x available backend x planned method), store "
        "metrics, write the report. Finished jobs are reused.",
    )
    p.add_argument("spec", nargs="?", help="batch spec (TOML); default: pipeline/batch/default_spec.toml")
    p.add_argument("--store", default="results/visreuse.sqlite", help="results store (SQLite)")
    p.add_argument("--out", default="results", help="folder for job outputs (jobs/) and reports (reports/)")
    p.add_argument(
        "--jobs",
        type=int,
        default=1,
        help="parallel render processes (default 1: the native backends are multithreaded)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--strict", action="store_true", help="refuse scenes with any approximated feature (exit 1 if one is refused)"
    )
    p.add_argument(
        "--no-wait",
        action="store_true",
        help="refuse (exit 1) instead of waiting when another run holds the --out folder",
    )
    p.add_argument(
        "--seed-offset",
        type=int,
        default=0,
        metavar="N",
        help="add N to every method seed of the spec: a replicate run whose verdicts should read the same "
        "(references keep their seed and are reused)",
    )
    add_json_argument(p)
    add_executor_arguments(p)
    p.set_defaults(handler=handle)


def add_json_argument(p) -> None:
    p.add_argument(
        "--json", action="store_true", help="print the outcome as one JSON object on stdout instead of the report path"
    )


def summary_dict(summary, index) -> dict:
    """What --json prints for a batch (run and nightly)."""
    return {
        "run_id": summary.run_id,
        "counts": summary.counts,
        "problems": summary.problems,
        "manifest": str(summary.manifest) if summary.manifest else None,
        "report": str(index),
    }


def add_executor_arguments(p) -> None:
    """--executor/--scheduler, shared with `visreuse nightly`."""
    p.add_argument(
        "--executor",
        choices=("local", "dask"),
        default="local",
        help="local process pool (default) or a Dask distributed cluster",
    )
    p.add_argument("--scheduler", help="Dask scheduler address (tcp://HOST:8786) for --executor dask")


def make_executor(args, command: str):
    """-> (executor or None for the local default, out folder) or raises SystemExit(2) on bad use."""
    if args.executor == "local":
        if args.scheduler:
            print(f"visreuse {command}: --scheduler needs --executor dask", file=sys.stderr)
            raise SystemExit(2)
        return None, args.out
    if not args.scheduler:
        print(f"visreuse {command}: --executor dask needs --scheduler ADDRESS", file=sys.stderr)
        raise SystemExit(2)
    from core.extras import missing

    if missing("distributed"):
        print(f"visreuse {command}: --executor dask: {missing('distributed')}", file=sys.stderr)
        raise SystemExit(2)
    from pipeline.batch.dask_executor import DaskExecutor

    # Workers run in their own working folders: give them absolute output paths.
    return DaskExecutor(args.scheduler), str(Path(args.out).resolve())


def handle(args) -> int:
    from pipeline.batch import spec as spec_mod
    from pipeline.batch.run import run_batch, run_folder
    from pipeline.store import STORE_ERRORS

    try:
        spec = spec_mod.load(args.spec).with_seed_offset(args.seed_offset)
    except spec_mod.SpecError as e:
        print(f"visreuse run: {e}", file=sys.stderr)
        return 2
    if any(s < 0 for s in spec.seeds + spec.sequential_seeds + sum(spec.seeds_by_backend.values(), [])):
        print(f"visreuse run: --seed-offset {args.seed_offset}: a seed would be negative", file=sys.stderr)
        return 2
    executor, out = make_executor(args, "run")
    extra: dict[str, Any] = {}
    if args.strict:
        from functools import partial

        from pipeline.batch.scenes import load_scene_info

        extra["scene_info"] = partial(load_scene_info, strict=True)
    try:
        summary = run_batch(
            spec,
            args.store,
            out,
            workers=args.jobs,
            executor=executor,
            progress=not args.no_progress,
            wait=not args.no_wait,
            **extra,
        )
    except ResultsFolderBusy as e:
        print(f"visreuse run: {e}", file=sys.stderr)
        return 1
    except STORE_ERRORS as e:  # the store could not be opened or written: the run is not recorded
        print(f"visreuse run: store {args.store} not written: {type(e).__name__}: {e}", file=sys.stderr)
        return 1
    for problem in summary.problems:
        log.error("%s", problem)
    c = summary.counts
    log.info(
        "run %s: %s ok (%s cached), %s failed, %s skipped%s",
        summary.run_id,
        c["ok"],
        c["cached"],
        c["failed"],
        c["skipped"],
        f", {len(summary.write_failures)} not written or not scored" if summary.write_failures else "",
    )
    start = time.perf_counter()
    index = report_or_problem(args.store, summary.run_id, run_folder(args.out, summary.run_id), "run")
    log_phases(args.store, summary, time.perf_counter() - start)
    if index is None:
        return 1
    print(json.dumps(summary_dict(summary, index), indent=1) if args.json else index)
    return 1 if c["failed"] or summary.write_failures or (args.strict and summary.problems) else 0


def log_phases(store_path, summary, report_s: float) -> None:
    """Where the run's wall time went, one line a phase (pipeline/batch/phases.py); the report's
    time goes into the store beside the batch's phases."""
    from pipeline.batch.phases import lines
    from pipeline.store import Store

    phases = summary.phases | {"report": report_s}
    try:
        with Store(store_path) as store:
            store.record_phases(summary.run_id, {"report": report_s})
    except sqlite3.Error as e:
        log.warning("report time not recorded in %s: %s", store_path, e)
    for line in lines(phases, summary.workers):
        log.info("%s", line)


def report_or_problem(store_path, run_id: int, folder, command: str):
    """The report's index path, or None after recording why it could not be written (stderr and
    the store's problems)."""
    from pipeline.store import Store
    from reports.build import build_report

    try:
        return build_report(store_path, run_id, folder)
    except Exception as e:  # noqa: BLE001 - named, recorded, and a non-zero exit
        problem = f"report not written: {type(e).__name__}: {e}"
        print(f"visreuse {command}: {problem}", file=sys.stderr)
        try:
            with Store(store_path) as store:
                store.record_problem(run_id, problem)
        except Exception:  # noqa: BLE001 - the store itself is the trouble: said above
            pass
        return None
