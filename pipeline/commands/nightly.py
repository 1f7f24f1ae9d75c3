"""`visreuse nightly SPEC`: run the batch, compare it with the last finished run of the same
spec, store and print each regression, exit 1 when there is any (pipeline/batch/nightly.py)."""

from __future__ import annotations

import json
import logging
import sys
from datetime import UTC, datetime
from pathlib import Path

from .run import add_executor_arguments, add_json_argument, make_executor, summary_dict

log = logging.getLogger(__name__)


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "nightly",
        help="run a batch and fail on regressions against the previous run of the spec",
        description="Run the batch of SPEC, compare it with the latest earlier finished run of the "
        "same spec in the store, record the regressions (RMSPE, ms/frame, new NaNs, "
        "failed jobs, cross-backend disagreement) and show them in the report's trends. "
        "Exit 1 on any regression or failed job.",
    )
    p.add_argument("spec", help="batch spec (TOML)")
    p.add_argument("--store", default="results/visreuse.sqlite", help="results store (SQLite)")
    p.add_argument("--out", default="results", help="folder for job outputs (jobs/) and reports (reports/)")
    p.add_argument(
        "--thresholds",
        help="TOML: rmspe_rel, ms_frame_rel, ms_frame_min_ms, xref_margin, "
        "xref_fdr (defaults 0.10, 0.25, 1.0, 0.01, 0.01)",
    )
    p.add_argument(
        "--fresh",
        action="store_true",
        help="render every job again (into OUT/fresh/<UTC time>/) instead of reusing renders "
        "whose inputs and backend version (with its sources' digest) are unchanged: what "
        "catches library, compiler or driver changes under an unchanged version, and "
        "measures timings anew",
    )
    p.add_argument("--jobs", type=int, default=1, help="parallel render processes (local executor)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--junit",
        metavar="FILE",
        help="also write JUnit XML: one test case per (scene, backend, method), each "
        "regression and failed job a failure (for Jenkins, GitLab, GitHub)",
    )
    add_json_argument(p)
    add_executor_arguments(p)
    p.set_defaults(handler=handle)


def handle(args) -> int:
    from pipeline.batch import junit, nightly, triage
    from pipeline.batch import spec as spec_mod
    from pipeline.batch.lock import ResultsFolderBusy
    from pipeline.batch.run import run_batch, run_folder
    from pipeline.store import STORE_ERRORS, Store
    from reports.build import build_report

    try:
        spec = spec_mod.load(args.spec)
        thresholds = nightly.Thresholds.load(args.thresholds)
    except (spec_mod.SpecError, ValueError, OSError) as e:
        print(f"visreuse nightly: {e}", file=sys.stderr)
        return 2
    executor, out = make_executor(args, "nightly")
    jobs_root = Path(out) / "fresh" / datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ") if args.fresh else out
    try:  # run_batch opens the store and checks its schema before it renders anything
        summary = run_batch(
            spec,
            args.store,
            jobs_root,
            workers=args.jobs,
            executor=executor,
            progress=not args.no_progress,
            reports_root=out,
        )
    except ResultsFolderBusy as e:
        print(f"visreuse nightly: {e}", file=sys.stderr)
        return 1
    except STORE_ERRORS as e:
        print(f"visreuse nightly: store {args.store}: {type(e).__name__}: {e}", file=sys.stderr)
        return 1
    for problem in summary.problems:
        log.error("%s", problem)
    report = run_folder(out, summary.run_id) / "index.html"
    with Store(args.store) as store:
        baseline, found = nightly.check(store, summary.run_id, thresholds)
        if args.junit:
            junit.write(args.junit, store, summary.run_id, baseline, found, report)
    c = summary.counts
    log.info(
        "run %s: %s ok (%s cached), %s failed, %s skipped; baseline: %s",
        summary.run_id,
        c["ok"],
        c["cached"],
        c["failed"],
        c["skipped"],
        f"run {baseline}" if baseline else "none (first run of this spec)",
    )
    for r in found:
        log.error("REGRESSION %s: %s", r.kind, r.message)
    if found:
        log.error("triage: %s#%s (the most severe first)", report, triage.groups(found)[0].anchor)
    index = build_report(args.store, summary.run_id, report.parent)
    if args.json:
        print(
            json.dumps(
                summary_dict(summary, index)
                | {
                    "baseline_run_id": baseline,
                    "junit": args.junit,
                    "regressions": [
                        {
                            "kind": r.kind,
                            "message": r.message,
                            "card": f"{index}#{triage.anchor(r.scene, r.backend, r.method)}",
                        }
                        for r in found
                    ],
                },
                indent=1,
            )
        )
    else:
        print(index)
    return 1 if found or c["failed"] or summary.write_failures else 0
