"""`visreuse report [RUN_ID]`: rebuild a run's HTML report from the results store."""

from __future__ import annotations

import sys


def register(subparsers) -> None:
    p = subparsers.add_parser("report", help="regenerate the HTML report of a run from the store")
    p.add_argument("run_id", nargs="?", type=int, help="run id (default: the latest run)")
    p.add_argument("--store", default="results/visreuse.sqlite", help="results store (SQLite)")
    p.add_argument("--out", help="report folder (default: results/reports/run-<id>/ beside the store)")
    p.set_defaults(handler=handle)


def handle(args) -> int:
    from pathlib import Path

    from pipeline.store import STORE_ERRORS
    from reports.build import build_report

    if not Path(args.store).is_file():
        print(f"visreuse report: no results store at {args.store}", file=sys.stderr)
        return 2
    try:
        print(build_report(args.store, args.run_id, args.out))
    except KeyError as e:
        print(f"visreuse report: {e.args[0]}", file=sys.stderr)
        return 2
    except STORE_ERRORS as e:  # not a store, or a schema this visreuse cannot read
        print(f"visreuse report: store {args.store}: {type(e).__name__}: {e}", file=sys.stderr)
        return 1
    return 0
