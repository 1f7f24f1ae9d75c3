"""The method table (core/method_table.json): methods as rows of named switches, the
method parameters with their defaults and bounds, and the frame's passes.

It is the one definition every backend reads: Python and Mitsuba through this module, the
native binaries through the same JSON compiled into them (native_common/method_table.h.in).
A method that uses existing switches is one row of the JSON.
"""

from __future__ import annotations

import functools
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

TABLE_PATH = Path(__file__).with_name("method_table.json")


@dataclass(frozen=True)
class Method:
    id: str
    plan: str  # "always", or "colour": only where lights differ in colour
    initial_visibility: bool
    discard_invisible_initial: bool
    combine: str  # none | selected | wis
    carry_rgb: bool
    trace_final_visibility: bool
    reference: bool
    doc: str


@dataclass(frozen=True)
class Parameter:
    key: str
    type: str  # int | float | enum | screen (a length on the image)
    default: object
    pass_: str
    doc: str
    what: str  # a valid value, as error messages say it
    min: float | None = None
    max: float | None = None
    min_exclusive: bool = False
    values: tuple = ()

    def describe(self) -> str:
        """What a valid value is, in the words of an error message (the table's `what`)."""
        return self.what

    def parse(self, text: str):
        """The value of `text`, or ValueError saying what a valid value is."""
        text = str(text).strip()
        try:
            parsers: dict[str, Callable[[str], Any]] = {
                "int": int,
                "float": float,
                "enum": str,
                "screen": _screen_length,
            }
            value = parsers[self.type](text)
        except ValueError:
            raise ValueError(self.describe()) from None
        if not self.valid(value):
            raise ValueError(self.describe())
        return value

    def valid(self, value) -> bool:
        if self.type == "enum":
            return value in self.values
        if self.type == "screen" and isinstance(value, str):
            value = float(value[:-2])
        if value != value or value in (float("inf"), float("-inf")):
            return False
        if self.min is not None and (value <= self.min if self.min_exclusive else value < self.min):
            return False
        return self.max is None or value <= self.max


def _screen_length(text: str) -> float | str:
    """A screen-space length: '32' -> 32.0 (pixels at the table's reference_width, scaled with
    the render's width); '12px' -> '12.0px' (exact pixels at any width)."""
    if text.endswith("px"):
        return f"{float(text[:-2])}px"
    return float(text)


@functools.lru_cache(maxsize=1)
def table() -> dict:
    data = json.loads(TABLE_PATH.read_text())
    if data.get("format") != "visreuse-method-table" or data.get("version") != 1:
        raise ValueError(f"{TABLE_PATH}: not a version 1 method table")
    switches = data["switches"]
    for row in data["methods"]:
        for name, spec in switches.items():
            if row.get(name) not in spec["values"]:
                raise ValueError(
                    f"{TABLE_PATH}: method {row.get('id')!r}: switch {name}="
                    f"{row.get(name)!r} is not one of {spec['values']}"
                )
        if row["carry_rgb"] and row["combine"] != "wis":
            raise ValueError(f"{TABLE_PATH}: method {row['id']!r}: carry_rgb needs combine = wis")
    return data


@functools.lru_cache(maxsize=1)
def methods() -> dict[str, Method]:
    return {row["id"]: Method(**row) for row in table()["methods"]}


@functools.lru_cache(maxsize=1)
def parameters() -> dict[str, Parameter]:
    out = {}
    for row in table()["parameters"]:
        row = dict(row)
        row["pass_"] = row.pop("pass")
        row["values"] = tuple(row.get("values", ()))
        out[row["key"]] = Parameter(**row)
    return out


def passes() -> tuple[str, ...]:
    """Timing names of the frame's passes, in frame order: every backend times these."""
    return tuple(p["name"] for p in table()["passes"])


def resolved_params(method: str, params: dict) -> dict:
    """render.json's "resolved": the method's switches and every parameter as used (the native
    binaries write the same object from their compiled-in table)."""
    row = methods()[method]
    return {"switches": {name: getattr(row, name) for name in table()["switches"]}, "parameters": dict(params)}
