"""`visreuse backends [--json]`: the renderer plugins, their methods, and whether they run here."""

from __future__ import annotations

import json
from typing import Any


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "backends",
        help="list the renderer backends and their availability",
        description="Each renderer plugin of the visreuse.renderers "
        "entry-point group: version, methods, features, and "
        "whether it is available here (else why not).",
    )
    p.add_argument("--json", action="store_true", help="print the list as JSON")
    p.set_defaults(handler=_backends)


def describe(name: str, plugin) -> dict:
    """One backend's row; a plugin that fails to load or answer is listed with the error."""
    row: dict[str, Any] = {
        "name": name,
        "version": None,
        "methods": [],
        "features": [],
        "available": False,
        "reason": "",
    }
    if isinstance(plugin, Exception):
        row["reason"] = f"plugin failed to load: {type(plugin).__name__}: {plugin}"
        return row
    try:
        row["version"] = plugin.version()
        row["methods"] = list(plugin.methods)
        row["features"] = sorted(plugin.features)
        available, reason = plugin.availability()
        row["available"], row["reason"] = bool(available), reason or ""
    except Exception as e:  # a broken backend is reported, never crashes the listing
        row["available"] = False
        row["reason"] = f"plugin error: {type(e).__name__}: {e}"
    return row


def _backends(args) -> int:
    from renderers.registry import load_all

    rows = [describe(name, plugin) for name, plugin in load_all().items()]
    if args.json:
        print(json.dumps(rows, indent=1))
        return 0
    if not rows:
        print(
            "no renderer backends installed (entry-point group visreuse.renderers; "
            "is the package installed? pip install -e .)"
        )
        return 0
    for r in rows:
        state = "available" if r["available"] else f"unavailable: {r['reason']}"
        print(f"{r['name']:10s} {r['version'] or '?':12s} {state}")
        if r["methods"]:
            print(f"{'':10s} methods: {', '.join(r['methods'])}")
    return 0
