"""The seed's headline figures (the seed talk (docs/spec.md), docs/spec.md "Metrics") beside ours, in ratio.

Seed: "Biased visibility-reuse ReSTIR, 2 rays/pixel": previous method (wyman2021) 7.85 ms,
RMSPE 80.3%; ours (tokuyoshi2024) 7.86 ms, RMSPE 59.6% (1920x1080, RX 7900 XTX). Colour-leak
slide: Bitterli 2020's darkening bias RMSPE 15.3% vs tokuyoshi2024+bitterli2020 (darkening +
colour leak) 15.7%. Absolute ms and RMSPE depend on GPU, scene and resolution; the ratios are
what should carry over. `rows` takes one row per (scene, method) at the 2 rays/pixel default
schedule, with columns scene, method, rmspe, ms_frame, rays_per_pixel, rel_mean_error, leak
and bv.colour_bias (the colour part of the bias over seeds: pipeline/metrics/colour_bias.py).

The colour-leak rows come for each leak scene the run has: vpl_room first, the like-for-like
case (the seed's figure is on a VPL scene: white light, coloured walls, so the leak is in the
indirect light), then colour_leak (coloured lights, direct light only: ours beyond the seed).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

SHADOW_SCENE = "petit_coin"
LEAK_SCENES = ("vpl_room", "colour_leak")  # the seed's kind of scene first (VPLs), then direct light
PREVIOUS, OURS = "wyman2021", "tokuyoshi2024"
BITTERLI, COMBINED = "bitterli2020", "tokuyoshi2024+bitterli2020"
SEED = {
    "ms_previous": 7.85,
    "ms_ours": 7.86,
    "rmspe_previous": 0.803,
    "rmspe_ours": 0.596,
    "rmspe_bitterli": 0.153,
    "rmspe_combined": 0.157,
}
SEED_SETTING = "1920x1080, AMD RX 7900 XTX (GPU), the seed's own scenes (colour leak: a VPL scene)"


def needed(scenes_methods: set[tuple[str, str]]) -> bool:
    """Whether a run holds what the table needs (else the report leaves the section out)."""
    shadow = {(SHADOW_SCENE, PREVIOUS), (SHADOW_SCENE, OURS)} <= scenes_methods
    return shadow and any({(s, BITTERLI), (s, COMBINED)} <= scenes_methods for s in LEAK_SCENES)


def _value(rows: pd.DataFrame, scene: str, method: str, col: str) -> float:
    hit = rows[(rows.scene == scene) & (rows.method == method)]
    if hit.empty or col not in hit:
        return float("nan")
    return float(hit[col].iloc[0])


def _ratio(a: float, b: float) -> float:
    return a / b if np.isfinite(a) and np.isfinite(b) and b != 0 else float("nan")


def seed_table(rows: pd.DataFrame) -> list[dict]:
    """[{"row", "seed", "ours", "kind"}]; kind says how to print: pct, ratio, ms, f2, pp, pair,
    floor (an estimate and its noise floor)."""
    v = lambda s, m, c: _value(rows, s, m, c)  # noqa: E731
    ms_p, ms_o = v(SHADOW_SCENE, PREVIOUS, "ms_frame"), v(SHADOW_SCENE, OURS, "ms_frame")
    e_p, e_o = v(SHADOW_SCENE, PREVIOUS, "rmspe"), v(SHADOW_SCENE, OURS, "rmspe")
    table: list[dict] = [
        {
            "row": f"{SHADOW_SCENE}: rays/pixel {PREVIOUS} / {OURS}",
            "kind": "pair",
            "seed": (2.0, 2.0),
            "ours": (v(SHADOW_SCENE, PREVIOUS, "rays_per_pixel"), v(SHADOW_SCENE, OURS, "rays_per_pixel")),
        },
        {
            "row": f"{SHADOW_SCENE}: ms/frame {PREVIOUS} / {OURS}",
            "kind": "pair",
            "seed": (SEED["ms_previous"], SEED["ms_ours"]),
            "ours": (ms_p, ms_o),
        },
        {
            "row": f"{SHADOW_SCENE}: time ratio {OURS} / {PREVIOUS}",
            "kind": "ratio",
            "seed": SEED["ms_ours"] / SEED["ms_previous"],
            "ours": _ratio(ms_o, ms_p),
        },
        {"row": f"{SHADOW_SCENE}: RMSPE {PREVIOUS}", "kind": "pct", "seed": SEED["rmspe_previous"], "ours": e_p},
        {"row": f"{SHADOW_SCENE}: RMSPE {OURS}", "kind": "pct", "seed": SEED["rmspe_ours"], "ours": e_o},
        {
            "row": f"{SHADOW_SCENE}: RMSPE ratio {OURS} / {PREVIOUS}",
            "kind": "ratio",
            "seed": SEED["rmspe_ours"] / SEED["rmspe_previous"],
            "ours": _ratio(e_o, e_p),
        },
    ]
    for scene in LEAK_SCENES:
        if hit(rows, scene, BITTERLI) and hit(rows, scene, COMBINED):
            table += leak_rows(v, scene)
    return table


def hit(rows: pd.DataFrame, scene: str, method: str) -> bool:
    return bool(((rows.scene == scene) & (rows.method == method)).any())


def leak_rows(v, scene: str) -> list[dict]:
    """The seed's colour-leak slide on one scene: Bitterli's darkening against darkening plus
    the colour leak of WIS visibility reuse, and what our metrics add (luminance bias, leak)."""
    e_b, e_c = v(scene, BITTERLI, "rmspe"), v(scene, COMBINED, "rmspe")
    nan = float("nan")
    return [
        {"row": f"{scene}: RMSPE {BITTERLI} (darkening)", "kind": "pct", "seed": SEED["rmspe_bitterli"], "ours": e_b},
        {
            "row": f"{scene}: RMSPE {COMBINED} (darkening + colour leak)",
            "kind": "pct",
            "seed": SEED["rmspe_combined"],
            "ours": e_c,
        },
        {
            "row": f"{scene}: RMSPE added by colour leak ({COMBINED} - {BITTERLI})",
            "kind": "pp",
            "seed": SEED["rmspe_combined"] - SEED["rmspe_bitterli"],
            "ours": e_c - e_b,
        },
        {
            "row": f"{scene}: luminance bias {BITTERLI}",
            "kind": "pct",
            "seed": nan,
            "ours": v(scene, BITTERLI, "rel_mean_error"),
        },
        {
            "row": f"{scene}: luminance bias {COMBINED}",
            "kind": "pct",
            "seed": nan,
            "ours": v(scene, COMBINED, "rel_mean_error"),
        },
        {"row": f"{scene}: colour leak {BITTERLI}", "kind": "pct", "seed": nan, "ours": v(scene, BITTERLI, "leak")},
        {"row": f"{scene}: colour leak {COMBINED}", "kind": "pct", "seed": nan, "ours": v(scene, COMBINED, "leak")},
        {
            "row": f"{scene}: colour bias {BITTERLI}",
            "kind": "floor",
            "seed": nan,
            "ours": (v(scene, BITTERLI, "bv.colour_bias"), v(scene, BITTERLI, "bv.colour_bias_floor")),
        },
        {
            "row": f"{scene}: colour bias {COMBINED}",
            "kind": "floor",
            "seed": nan,
            "ours": (v(scene, COMBINED, "bv.colour_bias"), v(scene, COMBINED, "bv.colour_bias_floor")),
        },
    ]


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
    }[kind]


def markdown(table: list[dict], our_setting: str) -> str:
    lines = [f"| quantity | seed ({SEED_SETTING}) | ours ({our_setting}) |", "|---|---|---|"]
    for r in table:
        lines.append(f"| {r['row']} | {fmt(r['seed'], r['kind'])} | {fmt(r['ours'], r['kind'])} |")
    return "\n".join(lines)
