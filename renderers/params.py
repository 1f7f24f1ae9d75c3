"""Method ids and method parameters, validated once for every backend.

Both come from the method table (renderers/method_table.json). Each backend receives the
validated dict in `--set`-style `key=value` form; defaults are RTXDI's (docs/spec.md).
"""
from __future__ import annotations

from .method_table import methods, parameters

METHODS = tuple(methods())          # method ids, in the table's order
# key -> (default, parser, check, what a valid value is): the table's parameters
PARAMETERS = {key: (p.default, p.parse, p.valid, p.describe()) for key, p in parameters().items()}


class ParameterError(ValueError):
    pass


def validate_method(method: str) -> str:
    if method not in METHODS:
        raise ParameterError(f"unknown method {method!r}; methods: {', '.join(METHODS)}")
    return method


def parse_sets(items: list[str] | dict | None) -> dict:
    """`["m_init=16", ...]` or a dict -> a full, validated parameter dict (defaults filled in)."""
    given: dict = {}
    if isinstance(items, dict):
        given = {k: str(v) for k, v in items.items()}
    else:
        for item in items or []:
            if "=" not in item:
                raise ParameterError(f"--set {item!r}: expected key=value")
            k, v = item.split("=", 1)
            given[k.strip()] = v.strip()
    out = {}
    for key in given:
        if key not in PARAMETERS:
            raise ParameterError(f"unknown parameter {key!r}; parameters: {', '.join(PARAMETERS)}")
    for key, (default, parse, _check, what) in PARAMETERS.items():
        if key not in given:
            out[key] = default
            continue
        try:
            value = parse(given[key])
        except ValueError:
            raise ParameterError(f"parameter {key}={given[key]!r}: expected {what}") from None
        out[key] = value
    return out
