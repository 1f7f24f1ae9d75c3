"""Method ids and method parameters, validated once for every backend.

Both come from the method table (core/method_table.json). Each backend receives the
validated dict in `--set`-style `key=value` form; defaults are RTXDI's (docs/spec.md).

Screen-space parameters (the table's type "screen") are lengths on the image. A plain number is
in pixels of a REFERENCE_WIDTH-wide (1920x1080) render and is scaled with the render's width, so
a 320x180 run reuses the same share of the image as RTXDI's defaults do at 1080p; `NNpx` (e.g.
"12px") is an exact pixel length at any resolution. `pixel_params` turns both into the pixels a
backend takes, once, in Python: the backends only ever see pixels.
"""

from __future__ import annotations

from .method_table import methods, parameters, table

METHODS = tuple(methods())  # method ids, in the table's order
# key -> (default, parser, check, what a valid value is): the table's parameters
PARAMETERS = {key: (p.default, p.parse, p.valid, p.describe()) for key, p in parameters().items()}
REFERENCE_WIDTH = int(table()["reference_width"])
SCREEN_SPACE = tuple(key for key, p in parameters().items() if p.type == "screen")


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


def pixel_length(value: float | str, width: int) -> float:
    """A screen-space parameter's value (as parse_sets gives it) in pixels of a `width`-wide image."""
    if isinstance(value, str):
        return float(value[:-2])
    return float(value) * width / REFERENCE_WIDTH


def pixel_params(params: dict, width: int) -> dict:
    """Validated parameters with every screen-space one in pixels of a `width`-wide render: what
    the backends take (and what render.json records as `params`)."""
    return {k: pixel_length(v, width) if k in SCREEN_SPACE else v for k, v in params.items()}
