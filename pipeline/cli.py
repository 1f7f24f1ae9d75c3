"""`visreuse`: the command line. Each subcommand lives in pipeline/commands/<name>.py and
exposes `register(subparsers)`; the handler it sets returns the exit code."""
from __future__ import annotations

import argparse
import importlib
import sys

# One module per command; the order is the order of `visreuse --help`.
COMMANDS = ["scenes", "plan", "backends", "render", "run", "report", "sweep", "bench", "reproduce", "nightly",
            "serve"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="visreuse",
        description="Evaluate visibility reuse for ReSTIR: USD scenes in; EXR images, timings, "
                    "metrics and an HTML report out.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMANDS:
        importlib.import_module(f"pipeline.commands.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except KeyboardInterrupt:
        print("visreuse: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
