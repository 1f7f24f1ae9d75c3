"""`visreuse compare RUN_A RUN_B`: what got worse from run A to run B, for any two runs of the
store, by the rules of `visreuse nightly` (pipeline/batch/nightly.py): the triage cards written
as a page (reports/triage_page.py), the page's path (or --json) on stdout, each regression on
stderr, exit 1 when there is any. Read-only: the store's own nightly records stay as they are."""

from __future__ import annotations

import json
import logging
import sys
from pathlib import Path

log = logging.getLogger(__name__)


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "compare",
        help="triage cards of run B's regressions against run A (any two runs of the store)",
        description="Compare run B with run A (the baseline) as `visreuse nightly` compares a night with "
        "the last good one: jobs matched by scene, backend, method, parameters and seed; failed jobs, new "
        "NaNs, RMSPE and ms/frame rises beyond the thresholds, and run B's cross-backend disagreements. "
        "Writes a page of triage cards (both runs' images, their difference, the commits between) and "
        "exits 1 on any regression.",
    )
    p.add_argument("run_a", type=int, metavar="RUN_A", help="the baseline run (before)")
    p.add_argument("run_b", type=int, metavar="RUN_B", help="the run checked against it (after)")
    p.add_argument("--store", default="results/visreuse.sqlite", help="results store (SQLite)")
    p.add_argument("--out", help="page folder (default: compare-A-B/ in the reports folder beside the store)")
    p.add_argument("--thresholds", help="TOML, as `visreuse nightly --thresholds`")
    p.add_argument(
        "--json", action="store_true", help="print the outcome as one JSON object on stdout instead of the page path"
    )
    p.set_defaults(handler=handle)


def handle(args) -> int:
    from pipeline.batch import nightly, triage
    from pipeline.store import STORE_ERRORS, Store
    from reports.triage_page import build_compare_page, default_out

    if not Path(args.store).is_file():
        print(f"visreuse compare: no results store at {args.store}", file=sys.stderr)
        return 2
    try:
        thresholds = nightly.Thresholds.load(args.thresholds)
    except (ValueError, OSError) as e:
        print(f"visreuse compare: {e}", file=sys.stderr)
        return 2
    try:
        with Store(args.store) as store:
            known = set(int(i) for i in store.runs().id)
            missing = [str(r) for r in (args.run_a, args.run_b) if r not in known]
            if missing:
                print(f"visreuse compare: no run {', '.join(missing)} in {args.store}", file=sys.stderr)
                return 2
            found = nightly.compare(store, args.run_b, args.run_a, thresholds)
            same = nightly.same_spec(store, args.run_a, args.run_b)
            out = Path(args.out) if args.out else default_out(args.store, args.run_a, args.run_b)
            index = build_compare_page(store, args.run_a, args.run_b, found, out, thresholds, same)
    except STORE_ERRORS as e:
        print(f"visreuse compare: store {args.store}: {type(e).__name__}: {e}", file=sys.stderr)
        return 1
    if not same:
        log.warning(
            "runs %s and %s are of different specs: only the jobs both ran are compared", args.run_a, args.run_b
        )
    for r in found:
        log.error(
            "REGRESSION %s: %s (card %s#%s)", r.kind, r.message, index, triage.anchor(r.scene, r.backend, r.method)
        )
    log.info("run %s against run %s: %d regression(s)", args.run_b, args.run_a, len(found))
    if args.json:
        print(
            json.dumps(
                {
                    "baseline_run_id": args.run_a,
                    "run_id": args.run_b,
                    "same_spec": same,
                    "page": str(index),
                    "regressions": [
                        r.to_row() | {"card": f"{index}#{triage.anchor(r.scene, r.backend, r.method)}"} for r in found
                    ],
                },
                indent=1,
            )
        )
    else:
        print(index)
    return 1 if found else 0
