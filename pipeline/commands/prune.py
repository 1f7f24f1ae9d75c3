"""`visreuse prune`: remove the renders no recent run of the store refers to (pipeline/batch/prune.py)."""

from __future__ import annotations

import sys


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "prune",
        help="remove job folders no recent run refers to (the store's metrics stay)",
        description="Remove the job folders under --out that runs of --store rendered or reused, "
        "unless one of its latest --keep-runs runs refers to them. A rebuilt backend gets new job "
        "keys, so each renderer change leaves the previous batch's frames behind. Folders the store "
        "does not know are left alone. Reports of pruned runs show no images for those jobs.",
    )
    p.add_argument("--store", default="results/visreuse.sqlite", help="results store (SQLite)")
    p.add_argument("--out", default="results", help="the results folder the runs wrote their jobs to")
    p.add_argument(
        "--keep-runs", type=int, default=1, metavar="N", help="keep the jobs of the latest N runs (default 1)"
    )
    p.add_argument("--dry-run", action="store_true", help="only say what would be removed")
    p.set_defaults(handler=handle)


def handle(args) -> int:
    from pipeline.batch.lock import ResultsFolderBusy
    from pipeline.batch.prune import PruneError, prune

    if args.keep_runs < 1:
        print(
            f"visreuse prune: --keep-runs {args.keep_runs}: expected an integer >= 1 (the latest run is always kept)",
            file=sys.stderr,
        )
        return 2
    try:
        result = prune(args.store, args.out, keep_runs=args.keep_runs, dry_run=args.dry_run)
    except PruneError as e:
        print(f"visreuse prune: {e}", file=sys.stderr)
        return 2
    except ResultsFolderBusy as e:
        print(f"visreuse prune: {e}", file=sys.stderr)
        return 1
    verb = "would remove" if args.dry_run else "removed"
    runs = ", ".join(str(r) for r in result.kept_runs) or "none"
    print(
        f"visreuse prune: {verb} {len(result.removed)} job folders ({result.bytes / 1e9:.2f} GB); kept "
        f"{result.kept} of run(s) {runs}; left {result.unknown} this store does not know"
        + (f"; removed {result.stale} staging folders of killed runs" if result.stale else "")
        + (
            f"; {verb} {result.denoised} denoised frames ({result.denoised_bytes / 1e9:.2f} GB)"
            if result.denoised
            else ""
        )
    )
    return 0
