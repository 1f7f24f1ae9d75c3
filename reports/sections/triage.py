"""Triage: a run's regressions against its baseline, one card per (scene, backend, method)
(pipeline/batch/triage.py groups and orders them, most severe first), so a night that got worse
is read on one page: what job (identity, seeds, keys, backend versions), what moved (each
regression's metric before -> after and the threshold it crossed), the baseline's and this run's
last frame side by side and in the gallery's viewer (exposure stops, wipe, zoom), their relative
difference of luminance with its colour bar, and what changed in the code (both git revisions,
the `A..B` commits with their subjects when both are in this checkout's history).

`build(ctx)` reads what `visreuse nightly` stored for the run; `cards(...)` draws any list of
regressions between two runs (`visreuse compare`, reports/triage_page.py)."""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable

import numpy as np

from core.provenance import ROOT, commits_between
from core.rec709 import luminance
from pipeline.batch import triage
from pipeline.batch.nightly import CROSS_BACKEND, IDENTITY, Regression
from pipeline.metrics.rmspe import relative_error

from .. import images as im
from .overview import params_label
from .scene import _last_frame

# The difference map saturates at the smallest of these that holds 99% of its pixels: a 3%
# regression reads at ±5%, not as a faint tint on the galleries' ±100% scale.
DIFF_LIMITS = (0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0)
GIT_ROOT = ROOT  # the checkout whose history lists the commits between two runs' revisions
WORDS = {
    "job_failed": "job failed",
    "metrics_failed": "metrics failed",
    "nan": "metric lost",
    "cross_backend": "disagrees with the cross-reference",
    "rmspe": "RMSPE up",
    "ms_frame": "slower",
}


def build(ctx) -> dict:
    rows = ctx.store.regressions(ctx.run_id)
    if rows.empty:
        return {"cards": []}
    found = triage.from_rows(rows)
    baselines = [int(b) for b in rows.baseline_run_id.dropna().unique()]
    return cards(ctx.store, ctx.run_id, baselines[0] if baselines else None, found, ctx.path)


def cards(
    store, run_id: int, baseline_id: int | None, regressions: list[Regression], path: Callable[[str, str], tuple]
) -> dict:
    """The section's data: path(sub, name) -> (file to write, its URL), as ReportContext.path."""
    run = store.run(run_id)
    base = store.run(baseline_id) if baseline_id is not None else None
    jobs = store.jobs(run_id)
    base_jobs = store.jobs(baseline_id) if baseline_id is not None else jobs.iloc[:0]
    code = commits_between(base["git_revision"], run["git_revision"], GIT_ROOT) if base is not None else None
    bars: dict[float, str] = {}
    drawn = []
    for g in triage.groups(regressions):
        drawn.append(_card(g, run_id, baseline_id, jobs, base_jobs, path, bars))
    return {
        "run": run_id,
        "baseline": baseline_id,
        "count": len(regressions),
        "cards": drawn,
        "code": code,
        "revisions": {"run": run.get("git_revision") or "unknown", "baseline": (base or {}).get("git_revision")},
        "versions": _version_changes(base, run) if base is not None else [],
    }


def _version_changes(base: dict, run: dict) -> list[dict]:
    """Backends and packages whose version differs between the two runs."""
    out = []
    for what in ("backend_versions", "package_versions"):
        a, b = base.get(what) or {}, run.get(what) or {}
        for name in sorted(set(a) | set(b)):
            if a.get(name) != b.get(name):
                out.append({"name": name, "before": a.get(name, "absent"), "after": b.get(name, "absent")})
    return out


def _number(metric: str | None, v: float | None) -> str:
    if v is None or not math.isfinite(v):
        return "–"
    if metric == "xref.rel_mean_error":
        return f"{100 * v:+.2f}%"
    if metric == "ms_frame":
        return f"{v:.2f} ms"
    return f"{v:.4g}"


def _change(r: Regression) -> str:
    if r.before is None or r.after is None:
        return ""
    if r.kind == "cross_backend":
        return f"{100 * (r.after - r.before):+.2f} pp"
    return f"{(r.after - r.before) / r.before:+.0%}" if r.before else ""


def _threshold(r: Regression) -> str:
    if r.threshold is None:
        return "any" if r.kind in ("job_failed", "metrics_failed", "nan") else ""
    if r.kind == "cross_backend":
        return f"|difference| > {r.threshold:.1%}, significantly"
    return f"rise > {r.threshold:.0%}"


def _row(r: Regression) -> dict:
    return {
        "kind": r.kind,
        "words": WORDS.get(r.kind, r.kind),
        "seed": "" if r.seed is None else r.seed,
        "params": params_label(r.params) if r.params else "",
        "metric": r.metric or "",
        "before": _number(r.metric, r.before),
        "after": _number(r.metric, r.after),
        "change": _change(r),
        "threshold": _threshold(r),
        "message": r.message,
    }


def _job(jobs, r: Regression):
    """The job a regression names: by key in its own run, else by identity."""
    hit = jobs[jobs.key == r.job_key] if r.job_key else jobs.iloc[:0]
    if hit.empty:
        hit = jobs
        for c in IDENTITY:
            hit = hit[hit[c] == getattr(r, c)]
    return hit.iloc[0] if len(hit) else None


def _card(g: triage.Group, run_id, baseline_id, jobs, base_jobs, path, bars: dict) -> dict:
    shown = next((r for r in g.regressions if r.seed is not None), None)
    card: dict = {
        "anchor": g.anchor,
        "title": " / ".join(str(p) for p in (g.scene, g.backend, g.method)) if g.scene else "the run",
        "kind": g.worst.kind,
        "kinds": [WORDS.get(k, k) for k in g.kinds],
        "rows": [_row(r) for r in g.regressions],
        "identity": [],
        "frames": None,
    }
    if shown is None:
        return card
    mine = jobs[(jobs.scene == g.scene) & (jobs.backend == g.backend) & (jobs.method == g.method)]
    now = _job(jobs, shown)
    then = _job(base_jobs, shown) if baseline_id is not None else None
    card["identity"] = _identity(g, shown, mine, now, then, run_id, baseline_id)
    card["frames"] = _frames(g, shown, now, then, run_id, baseline_id, path, bars)
    diff = card["frames"]["diff"]
    if "cross_backend" in g.kinds and baseline_id is not None and diff is not None:
        card["cross_reference"] = _cross_reference_moved(shown, jobs, base_jobs, baseline_id, diff["mean"])
    return card


def _cross_reference_moved(shown: Regression, jobs, base_jobs, baseline_id: int, mine: str) -> str | None:
    """A disagreement has two sides: how the cross-reference backend's frame of the same job
    moved between the runs beside this backend's (`mine`): the one that moved is the suspect."""
    twin = dataclasses.replace(shown, backend=CROSS_BACKEND, job_key=None)
    (now, _), (then, _) = _read(_job(jobs, twin)), _read(_job(base_jobs, twin))
    if now is None or then is None or not float(luminance(then).mean()) > 0:
        return None
    change = float(luminance(now).mean()) / float(luminance(then).mean()) - 1
    return (
        f"Since run {baseline_id} the whole-image mean of this job's frame moved by {mine} on {shown.backend} "
        f"and by {100 * change:+.2f}% on {CROSS_BACKEND}, the cross-reference."
    )


def _identity(g, shown, mine, now, then, run_id, baseline_id) -> list[tuple[str, str]]:
    seeds = sorted(int(s) for s in mine.seed.unique())
    rows = [
        ("job", f"{g.scene} / {g.backend} / {g.method}, parameters: {params_label(shown.params)}"),
        ("seeds", f"{len(g.seeds)} of {len(seeds)} regressed ({', '.join(map(str, g.seeds)) or 'none'})"),
        ("shown", f"seed {shown.seed}, the last frame"),
    ]
    for label, job, rid in (("this run", now, run_id), ("baseline", then, baseline_id)):
        if job is None:
            rows.append((f"run {rid}" if rid is not None else label, "no such job"))
            continue
        state = job.status + (" (render reused from an earlier run)" if int(job.cached or 0) else "")
        reason = f": {job.reason}" if job.reason else ""
        rows.append(
            (
                f"run {rid} ({label})",
                f"job {job.key[:16]}, {state}{reason}, {job.frames} frame(s), {g.backend} {job.backend_version or '(version unknown)'}",
            )
        )
    return rows


def _stops(img: np.ndarray, scale: float, path, name: str) -> dict[str, str]:
    stops = {}
    for s in im.EXPOSURES:
        file, url = path("images", f"{name}_{s:+d}.png")
        im.write_png(file, im.tonemapped(img, scale, s))
        stops[str(s)] = url
    return stops


def _read(job) -> tuple[np.ndarray | None, str]:
    if job is None:
        return None, "no such job"
    if job.status != "ok":
        return None, f"{job.status}: {job.reason or 'no reason given'}"
    try:
        return _last_frame(job.out), ""
    except (OSError, ValueError) as e:
        return None, f"its frames are not on disk any more ({type(e).__name__}; removed by `visreuse prune`?)"


def _frames(g, shown, now, then, run_id, baseline_id, path, bars: dict) -> dict:
    """Both runs' last frame at one exposure (the baseline's), their stops for the viewer, and
    the relative difference of luminance (this run against the baseline) with its colour bar."""
    tag = f"{g.anchor}_s{shown.seed}"
    after, why_after = _read(now)
    before, why_before = _read(then)
    lead = before if before is not None else after  # one exposure for both: the baseline's
    scale = im.auto_exposure(lead) if lead is not None else 1.0
    sides = []
    for label, img, why, rid in (("baseline", before, why_before, baseline_id), ("this run", after, why_after, run_id)):
        side: dict = {"label": f"run {rid} ({label})" if rid is not None else label, "why": why}
        if img is not None:
            side["stops"] = _stops(img, scale, path, f"{tag}_run{rid}")
            side["image"] = side["stops"]["0"]
        sides.append(side)
    out: dict = {"sides": sides, "diff": None, "viewer": None, "wipe": f"run {baseline_id} | run {run_id}"}
    if before is None or after is None:
        return out
    if before.shape != after.shape:
        out["diff_why"] = f"sizes differ: {before.shape[1]}x{before.shape[0]} -> {after.shape[1]}x{after.shape[0]}"
        return out
    rel = relative_error(luminance(after), luminance(before))
    finite = np.abs(rel[np.isfinite(rel)])
    p99 = float(np.percentile(finite, 99)) if finite.size else 0.0
    limit = next((x for x in DIFF_LIMITS if x >= p99), DIFF_LIMITS[-1])
    file, url = path("images", f"{tag}_diff.png")
    im.write_png(file, im.relative_error_map(rel, limit))
    if limit not in bars:
        bar_file, bars[limit] = path("images", f"colourbar_triage_{round(limit * 100)}.png")
        im.colour_bar(bar_file, "RdBu_r", -100 * limit, 100 * limit, "relative difference of luminance (%)")
    mean_before, mean_after = float(luminance(before).mean()), float(luminance(after).mean())
    out["diff"] = {
        "image": url,
        "bar": bars[limit],
        "limit": f"±{100 * limit:.0f}%",
        "mean": f"{100 * (mean_after / mean_before - 1):+.2f}%" if mean_before > 0 else "–",
        "changed": f"{np.mean(finite > 1e-6) if finite.size else 0.0:.0%}",
    }
    out["viewer"] = json.dumps([{"label": s["label"], "stops": s["stops"]} for s in sides])
    return out
