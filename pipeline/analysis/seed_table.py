"""The seed's headline figures (../shared/seed, METHODS.md "Metrics") beside ours, in ratio.

Seed: "Biased visibility-reuse ReSTIR, 2 rays/pixel": previous method (wyman2021) 7.85 ms,
RMSPE 80.3%; ours (tokuyoshi2024) 7.86 ms, RMSPE 59.6% (1920x1080, RX 7900 XTX). Colour-leak
slide: Bitterli 2020's darkening bias RMSPE 15.3% vs tokuyoshi2024+bitterli2020 (darkening +
colour leak) 15.7%. Absolute ms and RMSPE depend on GPU, scene and resolution; the ratios are
what should carry over. `rows` takes one row per (scene, method) at the 2 rays/pixel default
schedule, with columns scene, method, rmspe, ms_frame, rays_per_pixel, rel_mean_error, leak.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

SHADOW_SCENE, LEAK_SCENE = "petit_coin", "colour_leak"
PREVIOUS, OURS = "wyman2021", "tokuyoshi2024"
BITTERLI, COMBINED = "bitterli2020", "tokuyoshi2024+bitterli2020"
SEED = {"ms_previous": 7.85, "ms_ours": 7.86, "rmspe_previous": 0.803, "rmspe_ours": 0.596,
        "rmspe_bitterli": 0.153, "rmspe_combined": 0.157}
SEED_SETTING = "1920x1080, AMD RX 7900 XTX (GPU), the seed's own scenes (colour leak: a VPL scene)"


def needed(scenes_methods: set[tuple[str, str]]) -> bool:
    """Whether a run holds what the table needs (else the report leaves the section out)."""
    want = {(SHADOW_SCENE, PREVIOUS), (SHADOW_SCENE, OURS), (LEAK_SCENE, BITTERLI), (LEAK_SCENE, COMBINED)}
    return want <= scenes_methods


def _value(rows: pd.DataFrame, scene: str, method: str, col: str) -> float:
    hit = rows[(rows.scene == scene) & (rows.method == method)]
    if hit.empty or col not in hit:
        return float("nan")
    return float(hit[col].iloc[0])


def _ratio(a: float, b: float) -> float:
    return a / b if np.isfinite(a) and np.isfinite(b) and b != 0 else float("nan")


def seed_table(rows: pd.DataFrame) -> list[dict]:
    """[{"row", "seed", "ours", "kind"}]; kind says how to print: pct, ratio, ms, f2, pp."""
    v = lambda s, m, c: _value(rows, s, m, c)  # noqa: E731
    ms_p, ms_o = v(SHADOW_SCENE, PREVIOUS, "ms_frame"), v(SHADOW_SCENE, OURS, "ms_frame")
    e_p, e_o = v(SHADOW_SCENE, PREVIOUS, "rmspe"), v(SHADOW_SCENE, OURS, "rmspe")
    e_b, e_c = v(LEAK_SCENE, BITTERLI, "rmspe"), v(LEAK_SCENE, COMBINED, "rmspe")
    nan = float("nan")
    return [
        {"row": f"{SHADOW_SCENE}: rays/pixel {PREVIOUS} / {OURS}", "kind": "pair",
         "seed": (2.0, 2.0), "ours": (v(SHADOW_SCENE, PREVIOUS, "rays_per_pixel"), v(SHADOW_SCENE, OURS, "rays_per_pixel"))},
        {"row": f"{SHADOW_SCENE}: ms/frame {PREVIOUS} / {OURS}", "kind": "pair",
         "seed": (SEED["ms_previous"], SEED["ms_ours"]), "ours": (ms_p, ms_o)},
        {"row": f"{SHADOW_SCENE}: time ratio {OURS} / {PREVIOUS}", "kind": "ratio",
         "seed": SEED["ms_ours"] / SEED["ms_previous"], "ours": _ratio(ms_o, ms_p)},
        {"row": f"{SHADOW_SCENE}: RMSPE {PREVIOUS}", "kind": "pct", "seed": SEED["rmspe_previous"], "ours": e_p},
        {"row": f"{SHADOW_SCENE}: RMSPE {OURS}", "kind": "pct", "seed": SEED["rmspe_ours"], "ours": e_o},
        {"row": f"{SHADOW_SCENE}: RMSPE ratio {OURS} / {PREVIOUS}", "kind": "ratio",
         "seed": SEED["rmspe_ours"] / SEED["rmspe_previous"], "ours": _ratio(e_o, e_p)},
        {"row": f"{LEAK_SCENE}: RMSPE {BITTERLI} (darkening)", "kind": "pct", "seed": SEED["rmspe_bitterli"], "ours": e_b},
        {"row": f"{LEAK_SCENE}: RMSPE {COMBINED} (darkening + colour leak)", "kind": "pct",
         "seed": SEED["rmspe_combined"], "ours": e_c},
        {"row": f"{LEAK_SCENE}: RMSPE added by colour leak ({COMBINED} - {BITTERLI})", "kind": "pp",
         "seed": SEED["rmspe_combined"] - SEED["rmspe_bitterli"], "ours": e_c - e_b},
        {"row": f"{LEAK_SCENE}: luminance bias {BITTERLI}", "kind": "pct", "seed": nan,
         "ours": v(LEAK_SCENE, BITTERLI, "rel_mean_error")},
        {"row": f"{LEAK_SCENE}: luminance bias {COMBINED}", "kind": "pct", "seed": nan,
         "ours": v(LEAK_SCENE, COMBINED, "rel_mean_error")},
        {"row": f"{LEAK_SCENE}: colour leak {BITTERLI}", "kind": "pct", "seed": nan,
         "ours": v(LEAK_SCENE, BITTERLI, "leak")},
        {"row": f"{LEAK_SCENE}: colour leak {COMBINED}", "kind": "pct", "seed": nan,
         "ours": v(LEAK_SCENE, COMBINED, "leak")},
    ]


def fmt(value, kind: str) -> str:
    if kind == "pair":
        return " / ".join(fmt(x, "f2") for x in value)
    if value is None or not np.isfinite(value):
        return "–"
    return {"pct": f"{100 * value:.1f}%", "ratio": f"{value:.3f}", "f2": f"{value:.2f}",
            "pp": f"{100 * value:+.1f} pp"}[kind]


def markdown(table: list[dict], our_setting: str) -> str:
    lines = [f"| quantity | seed ({SEED_SETTING}) | ours ({our_setting}) |", "|---|---|---|"]
    for r in table:
        lines.append(f"| {r['row']} | {fmt(r['seed'], r['kind'])} | {fmt(r['ours'], r['kind'])} |")
    return "\n".join(lines)
