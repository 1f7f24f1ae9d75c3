"""Method ids and method parameters of METHODS.md, validated once for every backend.

Each backend receives the validated dict in `--set`-style `key=value` form; defaults are
RTXDI's (METHODS.md "Defaults worth matching").

Screen-space parameters (SCREEN_SPACE) are lengths on the image. A plain number is in pixels of
a REFERENCE_WIDTH-wide (1920x1080) render and is scaled with the render's width, so a 320x180 run
reuses the same share of the image as RTXDI's defaults do at 1080p; `NNpx` (e.g. "12px") is an
exact pixel length at any resolution. `pixel_params` turns both into the pixels a backend takes,
once, in Python: the backends only ever see pixels.
"""
from __future__ import annotations

METHODS = ("restir", "bitterli2020", "wyman2021", "tokuyoshi2024", "tokuyoshi2024+bitterli2020",
           "tokuyoshi2024-rgb", "reference")

# key -> (default, parser, check, what a valid value is)
_POS_INT = (lambda s: int(s), lambda v: v >= 1, "an integer >= 1")
_NONNEG_INT = (lambda s: int(s), lambda v: v >= 0, "an integer >= 0")
_POS_FLOAT = (lambda s: float(s), lambda v: v > 0, "a number > 0")
REFERENCE_WIDTH = 1920
SCREEN_SPACE = ("spatial_radius", "max_distance")


def _screen_length(text: str) -> float | str:
    """'32' -> 32.0 (px at REFERENCE_WIDTH, scaled); '12px' -> '12.0px' (exact pixels)."""
    text = text.strip()
    if text.endswith("px"):
        return f"{float(text[:-2])}px"
    return float(text)


def _positive_length(v) -> bool:
    return (float(v[:-2]) if isinstance(v, str) else v) > 0


_SCREEN = (_screen_length, _positive_length,
           f"a length > 0: px at {REFERENCE_WIDTH} wide, scaled with the width, or NNpx (exact pixels)")
PARAMETERS = {
    "m_init": (8, int, lambda v: 1 <= v <= 256, "an integer in [1, 256]"),   # initial light candidates
    "m_cap": (20, *_POS_INT),               # temporal history cap (in frames of M=1)
    "spatial_k": (1, int, lambda v: 0 <= v <= 16, "an integer in [0, 16]"),   # spatial neighbours
    "spatial_radius": (32.0, *_SCREEN),     # screen space (see SCREEN_SPACE)
    "mis": ("balance", str, lambda v: v in ("balance", "pairwise", "1/M"), "balance, pairwise or 1/M"),
    "rays": ("spatial", str, lambda v: v in ("spatial", "fraction", "age"), "spatial, fraction or age"),
    "spatial_fraction": (1.0, float, lambda v: 0.0 <= v <= 1.0, "a number in [0, 1]"),
    "max_age": (4, *_POS_INT),
    "max_distance": (16.0, *_SCREEN),       # screen space
    "temporal": (1, int, lambda v: v in (0, 1), "0 or 1"),
    "normal_threshold": (0.5, float, lambda v: -1.0 <= v <= 1.0, "a cosine in [-1, 1]"),
    "depth_threshold": (0.1, *_POS_FLOAT),  # relative view-depth difference
    "target": ("luminance", str, lambda v: v == "luminance",
               "luminance (per-channel targets are not implemented yet)"),
}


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
    for key, (default, parse, check, what) in PARAMETERS.items():
        if key not in given:
            out[key] = default
            continue
        try:
            value = parse(given[key])
        except ValueError:
            raise ParameterError(f"parameter {key}={given[key]!r}: expected {what}") from None
        if not check(value):
            raise ParameterError(f"parameter {key}={given[key]!r}: expected {what}")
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
