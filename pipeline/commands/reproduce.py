"""`visreuse reproduce MANIFEST`: render a run's jobs again and say whether the images match."""

from __future__ import annotations

import dataclasses
import json
import logging
import sys
from datetime import UTC, datetime
from pathlib import Path

log = logging.getLogger(__name__)


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "reproduce",
        help="re-render every job of a run manifest and compare the images",
        description="Re-render every job of MANIFEST (a run's manifest.json) into a fresh folder, "
        "never the cache, and print per job: bitwise (equal pixel hashes), "
        "statistical (shown within --margin of each other by the images' variance), differs, "
        "undecided (too noisy to tell), or failed. Exit 1 when any job differs, is "
        "undecided or fails.",
    )
    p.add_argument("manifest", help="manifest.json of a run (OUT/reports/run-<id>/manifest.json)")
    p.add_argument("--out", help="folder for the new renders (default: results/reproduce/<UTC time>)")
    p.add_argument(
        "--margin",
        type=float,
        default=None,
        help="equivalence margin of the whole-image means, relative (default 0.01)",
    )
    p.add_argument("--json", action="store_true", help="print the checks as one JSON object instead of the table")
    p.set_defaults(handler=handle)


def handle(args) -> int:
    from pipeline.batch import reproduce as rep

    if not Path(args.manifest).is_file():
        print(f"visreuse reproduce: no manifest at {args.manifest}", file=sys.stderr)
        return 2
    out = Path(args.out) if args.out else Path("results/reproduce") / datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
    try:
        result = rep.reproduce(args.manifest, out, margin=args.margin if args.margin is not None else rep.MARGIN)
    except (ValueError, KeyError) as e:
        print(f"visreuse reproduce: {args.manifest}: {e}", file=sys.stderr)
        return 2
    for w in result.warnings:
        log.warning("%s", w)
    counts: dict[str, int] = {}
    for c in result.checks:
        counts[c.verdict] = counts.get(c.verdict, 0) + 1
    if args.json:
        print(
            json.dumps(
                {
                    "ok": result.ok,
                    "counts": counts,
                    "out": str(out),
                    "warnings": result.warnings,
                    "checks": [_check_dict(c) for c in result.checks],
                },
                indent=1,
                default=str,
            )
        )
    else:
        print(rep.format_table(result.checks))
    log.info("%s; renders in %s", ", ".join(f"{n} {v}" for v, n in sorted(counts.items())), out)
    return 0 if result.ok else 1


def _check_dict(check) -> dict:
    if dataclasses.is_dataclass(check) and not isinstance(check, type):
        return dataclasses.asdict(check)
    return dict(vars(check))
