"""Per scene: the effect plan, and per backend the reference and each method's image (last
frame, one exposure for all, several stops for the viewer), its relative-error map and beside it
its HDR-FLIP map (pipeline.metrics.flip: the per-pixel value the FLIP metric averages), and the
colour-leak map where the plan measures leak. Each map has a colour bar. Where the run denoised
a method's frames, its denoised image follows its raw one (denoised.py)."""

from __future__ import annotations

import json

import numpy as np

from core.exr import read_exr
from core.rec709 import luminance
from pipeline.analysis.cross_reference import lead_backends
from pipeline.approximations import format_all
from pipeline.batch.evaluate import CROSS_REFERENCE_BACKEND
from pipeline.metrics.colour_leak import delta_e_itp
from pipeline.metrics.flip import flip_map
from pipeline.metrics.rmspe import relative_error
from renderers.base import RenderResult

from .. import images as im
from ..context import DEFAULT_PARAMS
from . import denoised

ERROR_LIMIT = 1.0  # +-100 % relative error saturates the false colour
DELTA_E_LIMIT = 20.0
FLIP_LIMIT = 1.0  # FLIP is in [0, 1]: the colour bar spans all of it


def colour_bars(ctx) -> dict[str, str]:
    """One colour-bar PNG per map kind, written once per report: kind -> URL."""
    bars = {
        "relerr": ("RdBu_r", -100 * ERROR_LIMIT, 100 * ERROR_LIMIT, "relative error of luminance (%)"),
        "flip": ("magma", 0.0, FLIP_LIMIT, "HDR-FLIP (0 = identical)"),
        "deltaE": ("magma", 0.0, DELTA_E_LIMIT, "ΔE ITP"),
    }
    urls = {}
    for kind, (cmap, lo, hi, label) in bars.items():
        path, urls[kind] = ctx.path("images", f"colourbar_{kind}.png")
        im.colour_bar(path, cmap, lo, hi, label)
    return urls


def _last_frame(out: str) -> np.ndarray:
    return read_exr(RenderResult.load(out).frames[-1]).rgb


def _last_frames(outs: list[str]) -> tuple[dict[str, np.ndarray], str | None]:
    """Each job folder's last frame, or what is missing: a run's folders can be gone since
    (`visreuse prune` keeps only the latest runs' renders; the store keeps every run's metrics)."""
    images = {}
    for out in outs:
        try:
            images[out] = _last_frame(out)
        except (OSError, ValueError) as e:
            return {}, f"its frames are not on disk any more ({out}: {type(e).__name__}; removed by `visreuse prune`?)"
    return images, None


def _shown_jobs(ctx, scene: str, backend: str):
    """The reference and, per method, the default-parameter job of the lowest seed."""
    j = ctx.jobs[(ctx.jobs.scene == scene) & (ctx.jobs.backend == backend) & (ctx.jobs.status == "ok")]
    ref = j[j.method == "reference"]
    methods = j[(j.method != "reference") & (j.params == DEFAULT_PARAMS)].sort_values("seed")
    return (ref.iloc[0] if len(ref) else None), methods.drop_duplicates("method")


def _plan(row) -> dict:
    plan = row.plan if isinstance(row.plan, dict) else {}
    return {
        "text": row.plan_text or "",
        "skipped": plan.get("skipped", []),
        "methods": plan.get("methods", []),
        "metrics": plan.get("metrics", []),
        "approximations": format_all(plan.get("approximations", [])),
    }


def build_scene(ctx, scene: str, row) -> dict:
    wants_leak = row is not None and any(
        (m.get("name") if isinstance(m, dict) else m) == "colour_leak" for m in (row.plan or {}).get("metrics", [])
    )
    backends = []
    run_backends = sorted(ctx.jobs[ctx.jobs.scene == scene].backend.unique())
    # FLIP maps where the batch scored FLIP (the same images: cached), not on every backend
    cross = (ctx.run.get("spec") or {}).get("cross_reference", CROSS_REFERENCE_BACKEND)
    mapped = lead_backends(cross, run_backends) if (ctx.run.get("spec") or {}).get("flip", True) else set()
    for backend in run_backends:
        ref_row, methods = _shown_jobs(ctx, scene, backend)
        if ref_row is None:
            backends.append({"name": backend, "missing": "no reference image (reference job not ok)"})
            continue
        images, missing = _last_frames([ref_row.out, *(m.out for m in methods.itertuples())])
        if missing:
            backends.append({"name": backend, "missing": missing})
            continue
        ref = images[ref_row.out]
        scale = im.auto_exposure(ref)
        tag = f"{scene}_{backend}".replace("/", "_")
        entries = []
        for label, out, key in [("reference", ref_row.out, ref_row.key)] + [
            (m.method, m.out, m.key) for m in methods.itertuples()
        ]:
            img = images[out]
            stops = {}
            for s in im.EXPOSURES:
                path, url = ctx.path("images", f"{tag}_{label}_{s:+d}.png")
                im.write_png(path, im.tonemapped(img, scale, s))
                stops[str(s)] = url
            entry = {"label": label, "stops": stops, "image": stops["0"]}
            if label != "reference":
                rel = relative_error(luminance(img), luminance(ref))
                path, entry["error_map"] = ctx.path("images", f"{tag}_{label}_relerr.png")
                im.write_png(path, im.relative_error_map(rel, ERROR_LIMIT))
                if backend in mapped:
                    flip_values, flip_mean = flip_map(img, ref)
                    path, entry["flip_map"] = ctx.path("images", f"{tag}_{label}_flip.png")
                    im.write_png(path, im.magnitude_map(flip_values, FLIP_LIMIT))
                    entry["flip_mean"] = f"{flip_mean:.3f}"
                if wants_leak:
                    path, entry["leak_map"] = ctx.path("images", f"{tag}_{label}_deltaE.png")
                    im.write_png(path, im.magnitude_map(delta_e_itp(img, ref), DELTA_E_LIMIT))
                metrics = ctx.wide[ctx.wide.job_key == key]
                if len(metrics):
                    m = metrics.iloc[0]
                    entry["caption"] = " · ".join(
                        f"{name} {100 * m[col]:.1f}%"
                        for col, name in (("rmspe", "RMSPE"), ("rel_mean_error", "mean error"), ("leak", "leak"))
                        if col in m and np.isfinite(m[col])
                    )
            entries.append(entry)
            after = denoised.gallery_entry(ctx, tag, label, out, key, scale) if label != "reference" else None
            if after is not None:  # beside the raw image, in the same viewer
                entries.append(after)
        backends.append(
            {
                "name": backend,
                "entries": entries,
                "leak": wants_leak,
                "viewer": json.dumps([{"label": e["label"], "stops": e["stops"]} for e in entries]),
            }
        )
    return {
        "name": scene,
        "plan": _plan(row) if row is not None else None,
        "backends": backends,
        "error_limit": int(100 * ERROR_LIMIT),
        "delta_e_limit": DELTA_E_LIMIT,
    }


def build(ctx) -> dict:
    rows = {r.name: r for r in ctx.scenes.itertuples()} if not ctx.scenes.empty else {}
    scenes = [build_scene(ctx, s, rows.get(s)) for s in ctx.scene_names()]
    return {"scenes": scenes, "colour_bars": colour_bars(ctx) if scenes else {}}
