"""Run one `visreuse` subcommand in-process through its own module's parser (so a test of one
command does not depend on every other command importing)."""

from __future__ import annotations

import argparse
import importlib


def run_command(name: str, *argv: str) -> int:
    from pipeline import console

    console.configure(0)  # as `visreuse` does: diagnostics and progress on stderr
    parser = argparse.ArgumentParser(prog="visreuse")
    sub = parser.add_subparsers(dest="command", required=True)
    importlib.import_module(f"pipeline.commands.{name}").register(sub)
    args = parser.parse_args([name, *map(str, argv)])
    return int(args.handler(args) or 0)
