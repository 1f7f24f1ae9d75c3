"""`visreuse`: the command line. Each subcommand lives in pipeline/commands/<name>.py and
exposes `register(subparsers)`; the handler it sets returns the exit code.

Conventions (docs/usage.md "Command-line conventions"): the command's output on stdout, diagnostics and
progress on stderr (pipeline/console.py); exit codes below, the same for every command."""

from __future__ import annotations

import argparse
import importlib
import sys

from . import console

# Exit codes of every command.
OK = 0  # done, nothing failed
FAILED = 1  # ran, but jobs failed, checks failed or regressions were found
USAGE = 2  # bad usage or bad input (argparse's own code too): nothing was run

# One module per command; the order is the order of `visreuse --help`.
COMMANDS = [
    "scenes",
    "plan",
    "backends",
    "render",
    "run",
    "report",
    "sweep",
    "bench",
    "reproduce",
    "nightly",
    "compare",
    "serve",
    "prune",
]


def version() -> str:
    from importlib import metadata

    try:
        return metadata.version("visreuse")
    except metadata.PackageNotFoundError:  # a checkout on PYTHONPATH, not installed
        return "unknown (not installed)"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="visreuse",
        description="Evaluate visibility reuse for ReSTIR: USD scenes in; EXR images, timings, "
        "metrics and an HTML report out.",
        epilog="Exit status: 0 ok, 1 failures or regressions, 2 bad usage or input.",
    )
    parser.add_argument("--version", action="version", version=f"visreuse {version()}")
    loud = parser.add_mutually_exclusive_group()
    loud.add_argument(
        "-q",
        "--quiet",
        action="store_const",
        const=-1,
        dest="verbosity",
        default=0,
        help="only warnings and errors on stderr (no progress)",
    )
    loud.add_argument(
        "-v", "--verbose", action="store_const", const=1, dest="verbosity", help="also debug detail on stderr"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMANDS:
        importlib.import_module(f"pipeline.commands.{name}").register(sub)
    return parser


def bad_input_errors() -> tuple[type[BaseException], ...]:
    """Exceptions that mean the user's input is wrong (exit 2) when a command lets one escape."""
    from core.interchange import InterchangeError
    from core.ir import SceneError
    from core.params import ParameterError

    from .batch.spec import SpecError

    return (SceneError, SpecError, ParameterError, InterchangeError, FileNotFoundError)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    console.configure(args.verbosity)
    try:
        return int(args.handler(args) or 0)
    except KeyboardInterrupt:
        print("visreuse: interrupted", file=sys.stderr)
        return 130
    except bad_input_errors() as e:
        print(f"visreuse {args.command}: {e}", file=sys.stderr)
        return USAGE


if __name__ == "__main__":
    sys.exit(main())
