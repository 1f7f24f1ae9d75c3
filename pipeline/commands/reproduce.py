"""`visreuse reproduce MANIFEST`: render a run's jobs again and say whether the images match."""
from __future__ import annotations

import sys
from datetime import datetime, UTC
from pathlib import Path


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "reproduce", help="re-render every job of a run manifest and compare the images",
        description="Re-render every job of MANIFEST (a run's manifest.json) into a fresh folder, "
                    "never the cache, and print per job: bitwise (equal pixel hashes), "
                    "statistical (shown within --margin of each other by the images' variance), differs, "
                    "undecided (too noisy to tell), or failed. Exit 1 when any job differs, is "
                    "undecided or fails.")
    p.add_argument("manifest", help="manifest.json of a run (OUT/reports/run-<id>/manifest.json)")
    p.add_argument("--out", help="folder for the new renders (default: results/reproduce/<UTC time>)")
    p.add_argument("--margin", type=float, default=None,
                   help="equivalence margin of the whole-image means, relative (default 0.01)")
    p.set_defaults(handler=handle)


def handle(args) -> int:
    from pipeline.batch import reproduce as rep
    if not Path(args.manifest).is_file():
        print(f"visreuse reproduce: no manifest at {args.manifest}", file=sys.stderr)
        return 2
    out = Path(args.out) if args.out else \
        Path("results/reproduce") / datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
    try:
        result = rep.reproduce(args.manifest, out, margin=args.margin if args.margin is not None else rep.MARGIN)
    except (ValueError, KeyError) as e:
        print(f"visreuse reproduce: {args.manifest}: {e}", file=sys.stderr)
        return 2
    for w in result.warnings:
        print(f"visreuse reproduce: warning: {w}", file=sys.stderr)
    print(rep.format_table(result.checks))
    counts: dict[str, int] = {}
    for c in result.checks:
        counts[c.verdict] = counts.get(c.verdict, 0) + 1
    print(", ".join(f"{n} {v}" for v, n in sorted(counts.items())) + f"; renders in {out}", file=sys.stderr)
    return 0 if result.ok else 1
