"""Benchmark outputs: results.json + results.csv, one SVG plot per suite, markdown tables."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

XLABEL = {
    "lights": "emitters",
    "triangles": "occluder triangles",
    "moving": "static triangles beside a moving box",
    "resolution": "pixels",
}
# (column, header, format) of each suite's markdown table
TABLE = {
    "lights": [
        ("x", "emitters", "d"),
        ("ms_frame", "ms/frame", ".2f"),
        ("ms_frame_ci", "95% interval", "s"),
        ("ms.emitters", "emitters ms", ".2f"),
        ("ms.initial", "initial ms", ".2f"),
        ("ns_per_candidate", "ns/candidate", ".2f"),
        ("rays_per_pixel", "rays/px", ".2f"),
        ("wall_s", "wall s", ".1f"),
    ],
    "triangles": [
        ("x", "triangles", "d"),
        ("ms_frame", "ms/frame", ".2f"),
        ("ms_frame_ci", "95% interval", "s"),
        ("ms.gbuffer", "gbuffer ms", ".2f"),
        ("raw_ray_ms", "raw-ray ms", ".2f"),
        ("total_over_raw", "total/raw", ".1f"),
        ("wall_s", "wall s", ".1f"),
    ],
    "moving": [
        ("x", "static triangles", "d"),
        ("ms_frame", "ms/frame", ".2f"),
        ("ms_frame_ci", "95% interval", "s"),
        ("ms.bvh", "bvh ms", ".2f"),
        ("ms.gbuffer", "gbuffer ms", ".2f"),
        ("wall_s", "wall s", ".1f"),
    ],
    "resolution": [
        ("res", "resolution", "s"),
        ("ms_frame", "ms/frame", ".2f"),
        ("ms_frame_ci", "95% interval", "s"),
        ("ns_per_pixel", "ns/pixel", ".1f"),
        ("rays_per_pixel", "rays/px", ".2f"),
        ("raw_ray_ms", "raw-ray ms", ".2f"),
        ("total_over_raw", "total/raw", ".1f"),
    ],
    "backends": [
        ("backend", "backend", "s"),
        ("traversal", "traversal", "s"),
        ("res", "resolution", "s"),
        ("ms_frame", "ms/frame", ".2f"),
        ("ms_frame_ci", "95% interval", "s"),
        ("ms.initial", "initial ms", ".2f"),
        ("rays_per_pixel", "rays/px", ".2f"),
        ("raw_ray_ms", "raw-ray ms", ".2f"),
        ("total_over_raw", "total/raw", ".1f"),
        ("wall_s", "wall s", ".1f"),
    ],
    "batch": [
        ("backend", "backend", "s"),
        ("jobs", "jobs", "d"),
        ("repeats", "repeats", "d"),
        ("wall_ci", "wall s [95% interval]", "s"),
        ("render_s", "render s", ".1f"),
        ("jobs_per_minute", "jobs/minute", ".0f"),
        ("overhead_ci", "overhead share [95% interval]", "s"),
        ("plan_s", "plan s", ".1f"),
        ("recording_s", "job recording s", ".1f"),
        ("startup_s", "renderer start-up and output s", ".1f"),
        ("workers_s", "workers and store s", ".1f"),
        ("score_s", "score s", ".1f"),
        ("manifest_s", "manifest s", ".1f"),
    ],
}


def frame(rows: list[dict]) -> pd.DataFrame:
    df = pd.DataFrame(rows)
    if not df.empty:
        df["res"] = df.width.astype(str) + "x" + df.height.astype(str)
        df["ns_per_pixel"] = 1e6 * df.ms_frame / (df.width * df.height)
        if "overhead_share_lo" in df:
            ok = df.suite == "batch"
            df.loc[ok, "wall_ci"] = [
                f"{m:.1f} [{lo:.1f}–{hi:.1f}]" + (" noisy" if n else "")
                for m, lo, hi, n in zip(df.wall_s[ok], df.wall_s_lo[ok], df.wall_s_hi[ok], df.noisy[ok])
            ]
            df.loc[ok, "overhead_ci"] = [
                f"{m:.0%} [{lo:.0%}–{hi:.0%}]"
                for m, lo, hi in zip(df.overhead_share[ok], df.overhead_share_lo[ok], df.overhead_share_hi[ok])
            ]
        if "ms_frame_lo" in df:
            df["ms_frame_ci"] = [
                f"{lo:.2f}–{hi:.2f}" + (" noisy" if noisy else "") if lo == lo else "–"
                for lo, hi, noisy in zip(df.ms_frame_lo, df.ms_frame_hi, df.noisy)
            ]
    return df


def write_data(df: pd.DataFrame, out: Path, meta: dict) -> None:
    out.mkdir(parents=True, exist_ok=True)
    df.to_csv(out / "results.csv", index=False)
    (out / "results.json").write_text(
        json.dumps({"meta": meta, "rows": json.loads(df.to_json(orient="records"))}, indent=1)
    )


def _yerr(g: pd.DataFrame):
    """Error bars from the median's interval (none for rows measured without one)."""
    if "ms_frame_lo" not in g:
        return None
    # an array, not Series: matplotlib reads a one-row Series as a scalar through float(), which
    # pandas deprecates (a FutureWarning on every one-backend plot)
    return np.array([(g.ms_frame - g.ms_frame_lo).clip(lower=0), (g.ms_frame_hi - g.ms_frame).clip(lower=0)])


def write_plots(df: pd.DataFrame, out: Path) -> list[Path]:
    paths = []
    for suite, xlabel in XLABEL.items():
        g = df[df.suite == suite]
        if g.empty:
            continue
        x = g.x.astype(float)
        fig, ax = plt.subplots(figsize=(5.5, 3.4))
        ax.errorbar(x, g.ms_frame, yerr=_yerr(g), marker="o", capsize=3, label="ms/frame (95% interval)")
        ax.plot(x, g["ms.initial"], marker="s", label="initial pass ms")
        if suite == "lights":
            ax.plot(x, g.ns_per_candidate, marker="^", label="initial ns/candidate")
        if g.raw_ray_ms.notna().any():
            ax.plot(x, g.raw_ray_ms, marker="x", label="raw Embree rays ms")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(xlabel)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
        path = out / f"{suite}.svg"
        fig.savefig(path, format="svg", bbox_inches="tight")
        plt.close(fig)
        paths.append(path)
    b = df[df.suite == "backends"]
    if not b.empty:
        fig, ax = plt.subplots(figsize=(4.5, 3.2))
        ax.bar(b.backend, b.ms_frame, yerr=_yerr(b), capsize=4)
        ax.set_ylabel(f"ms/frame at {b.res.iloc[0]}")
        path = out / "backends.svg"
        fig.savefig(path, format="svg", bbox_inches="tight")
        plt.close(fig)
        paths.append(path)
    return paths


def _cell(value, spec: str) -> str:
    if spec == "s":
        return str(value)
    try:
        if pd.isna(value):
            return "–"
        return format(int(value) if spec == "d" else float(value), spec)
    except (TypeError, ValueError):
        return str(value)


def growth(df: pd.DataFrame) -> list[str]:
    """One line per suite: how much its per-unit cost changes from the smallest to the largest
    size (1.0x = flat: the cost scales only with what the unit counts)."""
    lines = []
    for suite, col, unit in (
        ("lights", "ns_per_candidate", "ns per initial candidate"),
        ("triangles", "ms_frame", "ms per frame"),
        ("moving", "ms.bvh", "ms per frame rebuilding for the moving box"),
        ("resolution", "ns_per_pixel", "ns per pixel"),
    ):
        g = df[df.suite == suite].sort_values("x")
        if len(g) >= 2:
            a, b = g.iloc[0], g.iloc[-1]
            lines.append(
                f"- {suite}: {unit} {_cell(a[col], '.1f')} at {int(a.x)} -> {_cell(b[col], '.1f')} at "
                f"{int(b.x)} ({b[col] / a[col]:.2f}x for {b.x / a.x:.0f}x the {XLABEL[suite]})"
            )
    return lines


def markdown(df: pd.DataFrame) -> str:
    parts = ["\n".join(growth(df))] if growth(df) else []
    for suite, cols in TABLE.items():
        g = df[df.suite == suite]
        if g.empty:
            continue
        parts.append(f"**{suite}**\n\n| " + " | ".join(h for _, h, _ in cols) + " |\n|" + "---|" * len(cols))
        for r in g.to_dict("records"):
            parts[-1] += "\n| " + " | ".join(_cell(r.get(c), s) for c, _, s in cols) + " |"
    return "\n\n".join(parts) + "\n"
