"""One line per recorded approximation (Scene.approximations), shared by `scenes check`, the
effect plan and the report, so the three say the same thing."""

from __future__ import annotations

SHOWN_PRIMS = 3


def format_approximation(entry: dict) -> str:
    prims = list(entry.get("prims", []))
    shown = ", ".join(prims[:SHOWN_PRIMS])
    if len(prims) > SHOWN_PRIMS:
        shown += f" and {len(prims) - SHOWN_PRIMS} more prim(s)"
    label = "note" if entry.get("note") else "approximated"
    return f"{label}: {entry['kind']} x{entry.get('count', len(prims))} ({shown}): {entry.get('what', '')}"


def format_all(approximations: list[dict]) -> list[str]:
    return [format_approximation(a) for a in approximations]
