"""The talk's headline figures (Tokuyoshi 2024, docs/spec.md "Metrics") beside ours, in ratio.

Seed: "Biased visibility-reuse ReSTIR, 2 rays/pixel": previous method (wyman2021) 7.85 ms,
RMSPE 80.3%; ours (tokuyoshi2024) 7.86 ms, RMSPE 59.6% (1920x1080, RX 7900 XTX). Colour-leak
slide: Bitterli 2020's darkening bias RMSPE 15.3% vs tokuyoshi2024+bitterli2020 (darkening +
colour leak) 15.7%. Absolute ms and RMSPE depend on GPU, scene and resolution; the ratios are
what should carry over. `interval_table` takes one row per job (one seed) at the 2 rays/pixel
default schedule, with columns scene, method, seed and the scores (rmspe, rmspe.trimmed,
firefly_share, ms_frame, rays_per_shaded_pixel, rel_mean_error, leak, bv.colour_bias: the
colour part of the bias over seeds, pipeline/metrics/colour_bias.py).

The colour-leak rows come for each leak scene the run has: vpl_room first, the like-for-like
case (the talk's figure is on a VPL scene: white light, coloured walls, so the leak is in the
indirect light), then colour_leak (coloured lights, direct light only: ours beyond the talk).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from pipeline.metrics.fireflies import TOP_SHARE, fireflies

from .time_ratios import text as interval_text
from .time_ratios import time_ratio
from .timing import Interval

SHADOW_SCENE = "petit_coin"
LEAK_SCENES = ("vpl_room", "colour_leak")  # the talk's kind of scene first (VPLs), then direct light
PREVIOUS, OURS = "wyman2021", "tokuyoshi2024"
BITTERLI, COMBINED = "bitterli2020", "tokuyoshi2024+bitterli2020"
RESTIR = "restir"  # unbiased: the darkening is paired with it seed by seed
TALK = {
    "ms_previous": 7.85,
    "ms_ours": 7.86,
    "rmspe_previous": 0.803,
    "rmspe_ours": 0.596,
    "rmspe_bitterli": 0.153,
    "rmspe_combined": 0.157,
}
TALK_SETTING = "1920x1080, AMD RX 7900 XTX (GPU), the talk's own scenes (colour leak: a VPL scene)"


def needed(scenes_methods: set[tuple[str, str]]) -> bool:
    """Whether a run holds what the table needs (else the report leaves the section out)."""
    shadow = {(SHADOW_SCENE, PREVIOUS), (SHADOW_SCENE, OURS)} <= scenes_methods
    return shadow and any({(s, BITTERLI), (s, COMBINED)} <= scenes_methods for s in LEAK_SCENES)


def hit(rows: pd.DataFrame, scene: str, method: str) -> bool:
    return bool(((rows.scene == scene) & (rows.method == method)).any())


def fmt(value, kind: str) -> str:
    if kind == "pair":
        return " / ".join(fmt(x, "f2") for x in value)
    if kind == "floor":  # (estimate, the noise floor it can resolve)
        if isinstance(value, tuple):
            return f"{fmt(value[0], 'pct')} (floor {fmt(value[1], 'pct')})" if np.isfinite(value[0]) else "–"
        value, kind = value, "pct"
    if value is None or not np.isfinite(value):
        return "–"
    return {
        "pct": f"{100 * value:.1f}%",
        "ratio": f"{value:.3f}",
        "f2": f"{value:.2f}",
        "pp": f"{100 * value:+.1f} pp",
        "spct": f"{100 * value:+.1f}%",
    }[kind]


# The table with seed intervals (bench/talk_table.py, the report's section): one row a job (one
# seed) in, the ratios and differences taken seed by seed (the methods of a pair share the seed's
# random streams, so pairing takes out what they share), a 95 % t interval over the seeds; the
# time ratio the median of the seeds' ratios (time_ratios.py).
def reference_noise(rgb: np.ndarray, var: np.ndarray) -> tuple[float, float]:
    """(rms relative noise of the reference's luminance per pixel, relative SE of its
    whole-image mean), from the variance of the per-pixel mean in its var channels, over the
    pixels RMSPE scores (pipeline/metrics/rmspe.py's eps). The channels of one sample are
    counted as fully correlated (sd_Y = sum w_c sd_c): exact for white light, an upper bound
    otherwise. A method's RMSPE against this reference reads sqrt(RMSPE^2 + noise^2): the two
    are independent, so the cross term averages out over the pixels."""
    from core.rec709 import REC709, luminance
    from pipeline.metrics.rmspe import default_eps

    rgb, var = np.asarray(rgb, np.float64), np.maximum(np.asarray(var, np.float64), 0.0)
    y = luminance(rgb)
    sd = np.sqrt(var) @ REC709
    lit = y > default_eps(y)
    return float(np.sqrt(np.mean((sd[lit] / y[lit]) ** 2))), float(np.sqrt((sd**2).sum()) / y.sum())


TRIM = TOP_SHARE  # the share of pixels (the largest squared relative errors) trimmed_rmspe leaves out


def trimmed_rmspe(image: np.ndarray, reference: np.ndarray, share: float = TRIM) -> float:
    """RMSPE without the `share` of scored pixels with the largest squared relative error
    (pipeline/metrics/fireflies.py, the batch's `rmspe.trimmed`): at 1920x1080 a few hundred
    fireflies (both methods of a pair draw them alike: the same seed's streams) rule the plain
    RMSPE of a single frame and hide the difference the rest shows."""
    from core.rec709 import luminance

    return fireflies(luminance(image), luminance(reference), share)["rmspe.trimmed"]


def _per_seed(wide: pd.DataFrame, scene: str, method: str, col: str) -> dict[int, float]:
    hit = wide[(wide.scene == scene) & (wide.method == method)]
    return {} if col not in hit else {int(s): float(v) for s, v in zip(hit.seed, hit[col]) if np.isfinite(v)}


def _paired(a: dict[int, float], b: dict[int, float], fn) -> dict[int, float]:
    return {s: fn(a[s], b[s]) for s in sorted(set(a) & set(b))}


def _group_value(wide: pd.DataFrame, scene: str, method: str, col: str) -> float:
    values = list(_per_seed(wide, scene, method, col).values())
    return values[0] if values else float("nan")


def _ci(values: dict[int, float], common_variance: float = 0.0):
    from pipeline.analysis.significance import one_sample

    d = one_sample(values)
    return d.with_common_error(common_variance) if d is not None and common_variance else d


def interval_table(wide: pd.DataFrame, noise: dict[str, tuple[float, float]]) -> list[dict]:
    """[{"row", "talk", "ours", "kind"}] where ours is a significance.Difference (mean and its
    interval over seeds) or, for kind "floor", (estimate, noise floor). `noise`: scene ->
    reference_noise(...), whose pixel noise is taken out of the RMSPE ratio's second row and
    whose mean SE is added to the luminance biases' intervals (one reference for every seed)."""
    s, nan = SHADOW_SCENE, float("nan")
    err = {m: _per_seed(wide, s, m, "rmspe") for m in (PREVIOUS, OURS)}
    n_pix = noise.get(s, (0.0, 0.0))[0]
    clean = {m: {k: float(np.sqrt(max(v * v - n_pix * n_pix, 0.0))) for k, v in e.items()} for m, e in err.items()}
    ratio = lambda a, b: a / b  # noqa: E731
    talk_ratio = TALK["rmspe_ours"] / TALK["rmspe_previous"]
    table: list[dict] = [
        {
            "row": f"{s}: rays/shaded pixel {OURS}",
            "kind": "f2",
            "talk": 2.0,
            "ours": _ci(_per_seed(wide, s, OURS, "rays_per_shaded_pixel")),
        },
        {
            # seed by seed from the pair rendered back to back: the median and its interval
            "row": f"{s}: time ratio {OURS} / {PREVIOUS} (median of the seeds' ratios)",
            "kind": "ratio",
            "talk": TALK["ms_ours"] / TALK["ms_previous"],
            "ours": time_ratio(wide[wide.scene == s], OURS, PREVIOUS),
        },
        {"row": f"{s}: RMSPE {PREVIOUS}", "kind": "pct", "talk": TALK["rmspe_previous"], "ours": _ci(err[PREVIOUS])},
        {"row": f"{s}: RMSPE {OURS}", "kind": "pct", "talk": TALK["rmspe_ours"], "ours": _ci(err[OURS])},
        {
            "row": f"{s}: RMSPE ratio {OURS} / {PREVIOUS}",
            "kind": "ratio",
            "talk": talk_ratio,
            "ours": _ci(_paired(err[OURS], err[PREVIOUS], ratio)),
        },
    ]
    if "rmspe.trimmed" in wide:  # the batch scores it (pipeline/metrics/fireflies.py)
        trim = {m: _per_seed(wide, s, m, "rmspe.trimmed") for m in (PREVIOUS, OURS)}
        table.append(
            {
                "row": f"{s}: RMSPE ratio {OURS} / {PREVIOUS}, the top {100 * TRIM:.2g}% of pixels left out",
                "kind": "ratio",
                "talk": talk_ratio,
                "ours": _ci(_paired(trim[OURS], trim[PREVIOUS], ratio)),
            }
        )
    table.append(
        {
            "row": f"{s}: RMSPE ratio, the reference's noise ({100 * n_pix:.1f}% a pixel) taken out",
            "kind": "ratio",
            "talk": nan,
            "ours": _ci(_paired(clean[OURS], clean[PREVIOUS], ratio)),
        }
    )
    for m in (PREVIOUS, OURS):
        if "firefly_share" in wide:
            table.append(
                {
                    "row": f"{s}: share of {m}'s squared error in the top {100 * TRIM:.2g}% of pixels",
                    "kind": "pct",
                    "talk": nan,
                    "ours": _ci(_per_seed(wide, s, m, "firefly_share")),
                }
            )
        if "rmspe.trimmed" in wide:
            table.append(
                {
                    "row": f"{s}: RMSPE {m}, the top {100 * TRIM:.2g}% of pixels left out",
                    "kind": "pct",
                    "talk": nan,
                    "ours": _ci(trim[m]),
                }
            )
    for scene in LEAK_SCENES:
        if hit(wide, scene, BITTERLI) and hit(wide, scene, COMBINED):
            table += _leak_interval_rows(wide, scene, noise.get(scene, (0.0, 0.0))[1])
    return table


def _leak_interval_rows(wide: pd.DataFrame, scene: str, mean_se: float) -> list[dict]:
    nan = float("nan")
    err = {m: _per_seed(wide, scene, m, "rmspe") for m in (BITTERLI, COMBINED)}
    bias = {m: _per_seed(wide, scene, m, "rel_mean_error") for m in (RESTIR, BITTERLI, COMBINED)}
    over_restir = lambda a, b: (1 + a) / (1 + b) - 1  # noqa: E731  (same reference: it cancels)
    rows = [
        {
            "row": f"{scene}: RMSPE {BITTERLI} (darkening)",
            "kind": "pct",
            "talk": TALK["rmspe_bitterli"],
            "ours": _ci(err[BITTERLI]),
        },
        {
            "row": f"{scene}: RMSPE {COMBINED} (darkening + colour leak)",
            "kind": "pct",
            "talk": TALK["rmspe_combined"],
            "ours": _ci(err[COMBINED]),
        },
        {
            "row": f"{scene}: RMSPE added by colour leak ({COMBINED} - {BITTERLI})",
            "kind": "pp",
            "talk": TALK["rmspe_combined"] - TALK["rmspe_bitterli"],
            "ours": _ci(_paired(err[COMBINED], err[BITTERLI], lambda a, b: a - b)),
        },
    ]
    for m in (RESTIR, BITTERLI, COMBINED):
        if not bias[m]:
            continue
        rows.append(
            {
                "row": f"{scene}: luminance bias {m} (against the reference)",
                "kind": "spct",
                "talk": nan,
                "ours": _ci(bias[m], mean_se**2),
            }
        )
        if m != RESTIR and bias[RESTIR]:
            rows.append(
                {
                    "row": f"{scene}: darkening {m} (luminance over {RESTIR}'s, seed by seed)",
                    "kind": "spct",
                    "talk": nan,
                    "ours": _ci(_paired(bias[m], bias[RESTIR], over_restir)),
                }
            )
    for m in (BITTERLI, COMBINED):
        rows.append(
            {
                "row": f"{scene}: colour leak {m}",
                "kind": "spct",
                "talk": nan,
                "ours": _ci(_per_seed(wide, scene, m, "leak")),
            }
        )
        rows.append(
            {
                "row": f"{scene}: colour bias {m}",
                "kind": "floor",
                "talk": nan,
                "ours": (
                    _group_value(wide, scene, m, "bv.colour_bias"),
                    _group_value(wide, scene, m, "bv.colour_bias_floor"),
                ),
            }
        )
    return rows


def fmt_interval(value, kind: str) -> str:
    """A Difference as 'mean [lo, hi]' in the kind's unit; a floor pair or a plain value as fmt."""
    if value is None:
        return "–"
    if isinstance(value, Interval):  # a time ratio: the median of the seeds' ratios
        return interval_text(value)
    if kind == "floor" or not hasattr(value, "interval"):
        return fmt(value, kind)
    lo, hi = value.interval()
    if not np.isfinite(lo):
        return fmt(value.mean, kind)
    unit, digits = {"pct": (100, 1), "spct": (100, 1), "pp": (100, 1), "ratio": (1, 3), "f2": (1, 2)}[kind]
    if kind in ("spct", "pp") and max(abs(lo), abs(hi)) < 0.01:
        digits = 2
    tail = {"pct": "%", "spct": "%", "pp": " pp"}.get(kind, "")
    sign = "+" if kind in ("pp", "spct") else ""
    return f"{value.mean * unit:{sign}.{digits}f}{tail} [{lo * unit:.{digits}f}, {hi * unit:.{digits}f}]"


def interval_markdown(table: list[dict], our_setting: str) -> str:
    lines = [
        f"| quantity | talk ({TALK_SETTING}) | ours ({our_setting}; mean [95% t interval over seeds]) |",
        "|---|---|---|",
    ]
    for r in table:
        lines.append(f"| {r['row']} | {fmt(r['talk'], r['kind'])} | {fmt_interval(r['ours'], r['kind'])} |")
    return "\n".join(lines)
