"""Nightly regression check: compare a finished run with its baseline and name what got worse.

Baseline: the latest earlier *finished* run in the store whose spec is the same (the spec's
TOML content, not its file path: runs.spec without `_source`). A run of another spec is never
a baseline: its jobs differ, and every missing job would read as a regression. No baseline ->
nothing to compare, no regression (the first night of a spec).

Jobs are matched by what they are (scene, backend, method, params, seed), not by key: a
rebuilt backend with a new version string gives new keys for the same jobs.

Regressions (kind: what):
  job_failed      a job ok in the baseline is failed (or skipped) now
  metrics_failed  a job's metrics could not be computed (metrics_failed) now
  nan             a whole-job metric finite in the baseline is NaN or missing now
  rmspe           RMSPE up by more than `rmspe_rel` (relative)
  ms_frame        ms per frame up by more than `ms_frame_rel` and by more than `ms_frame_min_ms`
                  (tiny test renders take a few ms: scheduling noise alone is 25 % there)
  cross_backend   a backend's whole-image mean (last frame) disagrees with the cross-reference
                  backend's (embree) beyond `xref_margin`, significantly: per (scene, method,
                  params) and seed, d = xref.rel_mean_error of this backend's job less embree's
                  (both against embree's reference, evaluate.py); d's standard error is its
                  spread over the seeds (>= 3 seeds: paired, the backends share the random
                  numbers), else the images' variance (var channels for references, the spread
                  of the difference image's blocks otherwise); p of "|d| <= xref_margin"; flagged where it is significant after
                  Benjamini-Hochberg over every group of the run at `xref_fdr`. Checked on
                  every run, baseline or not: a disagreement is never "expected". The margin
                  (1%) leaves room for the camera-ray ties where two meshes meet (~0.5% of a
                  small cornell's mean); a 2% bias in one backend is caught, where the former
                  rule (xref.rmspe above the job's own RMSPE by 0.25) missed a 10% one.
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import pandas as pd

from pipeline.analysis.image_difference import beyond_margin_p
from pipeline.analysis.significance import Difference, bh_adjusted, two_sided_p

IDENTITY = ["scene", "backend", "method", "params", "seed"]


@dataclass
class Thresholds:
    rmspe_rel: float = 0.10
    ms_frame_rel: float = 0.25
    ms_frame_min_ms: float = 1.0
    xref_margin: float = 0.01
    xref_fdr: float = 0.01

    @classmethod
    def load(cls, path: str | Path | None) -> Thresholds:
        """A TOML file of these keys (any subset); unknown keys are errors."""
        if path is None:
            return cls()
        raw = tomllib.loads(Path(path).read_text())
        known = {f.name for f in fields(cls)}
        unknown = set(raw) - known
        if unknown:
            raise ValueError(
                f"{path}: unknown thresholds {', '.join(sorted(unknown))}; known: {', '.join(sorted(known))}"
            )
        return cls(**{k: float(v) for k, v in raw.items()})


@dataclass
class Regression:
    kind: str
    message: str
    job_key: str | None = None
    scene: str | None = None
    backend: str | None = None
    method: str | None = None
    params: str | None = None
    seed: int | None = None
    metric: str | None = None
    before: float | None = None
    after: float | None = None
    # The bound `after` crossed: a relative rise (rmspe, ms_frame) or the margin of the mean's
    # difference (cross_backend); None where any change is one (a failed job, a new NaN).
    threshold: float | None = None

    def to_row(self) -> dict:
        return asdict(self)


def _spec_content(spec_json: str) -> dict:
    spec = json.loads(spec_json)
    spec.pop("_source", None)
    return spec


def same_spec(store, a: int, b: int) -> bool:
    """Whether two runs ran the same spec (its content, wherever its file was)."""
    spec = dict(store.runs()[["id", "spec"]].itertuples(index=False))
    return _spec_content(spec[a]) == _spec_content(spec[b])


def baseline_run(store, run_id: int) -> int | None:
    runs = store.runs()
    this = runs[runs.id == run_id].iloc[0]
    same = runs[(runs.id < run_id) & runs.finished.notna()]
    same = same[[_spec_content(s) == _spec_content(this.spec) for s in same.spec]]
    return int(same.id.max()) if not same.empty else None


def _finite(v) -> bool:
    return v is not None and not (isinstance(v, float) and math.isnan(v))


def _jobs_with_metrics(store, run_id: int) -> pd.DataFrame:
    jobs = store.jobs(run_id)
    wide = store.metrics_wide(run_id)
    if wide.empty:
        return jobs.assign(job_key=jobs.key)
    return jobs.merge(
        wide.drop(columns=[c for c in IDENTITY if c in wide]), left_on="key", right_on="job_key", how="left"
    )


def _label(row) -> str:
    params = json.loads(row["params"]) if isinstance(row["params"], str) else row["params"]
    from core.params import parse_sets

    default = parse_sets({})
    changed = {k: v for k, v in params.items() if default.get(k) != v}
    extra = " " + ",".join(f"{k}={v}" for k, v in sorted(changed.items())) if changed else ""
    return f"{row['scene']}/{row['backend']}/{row['method']}{extra} seed {row['seed']}"


def _get(row, name):
    v = row.get(name) if hasattr(row, "get") else None
    return None if v is None or (isinstance(v, float) and math.isnan(v)) else float(v)


CROSS_BACKEND = "embree"


def _seed_differences(rows: pd.DataFrame, base: pd.DataFrame) -> tuple[Difference, str] | None:
    """One backend's xref.rel_mean_error less the cross-reference backend's, seed by seed: the
    mean over seeds and its standard error from each seed's (the images' variance), with what
    the Difference's `seeds` count: "seeds" (paired), else "image units" (pixels or blocks)."""
    if "xref.rel_mean_error_se" not in rows:
        return None
    base_by_seed = {int(r["seed"]): r for _, r in base.iterrows()}
    d, var = [], []
    for _, r in rows.iterrows():
        mine, se = _get(r, "xref.rel_mean_error"), _get(r, "xref.rel_mean_error_se")
        other = base_by_seed.get(int(r["seed"]))
        theirs = (
            0.0 if r["method"] == "reference" else (_get(other, "xref.rel_mean_error") if other is not None else None)
        )
        their_se = (
            0.0
            if r["method"] == "reference"
            else (_get(other, "xref.rel_mean_error_se") if other is not None else None)
        )
        if mine is None or se is None or theirs is None or their_se is None:
            continue
        d.append(mine - theirs)
        var.append(se**2 + their_se**2)
    if not d:
        return None
    n, mean = len(d), sum(d) / len(d)
    if n >= 3:  # paired by seed: the spread of d over seeds (the backends share the random numbers)
        se, units, word = math.sqrt(sum((x - mean) ** 2 for x in d) / (n - 1) / n), n, "seeds"
    else:
        se = math.sqrt(sum(var)) / n
        units, word = max(int(min(_get(r, "xref.units") or 2 for _, r in rows.iterrows())), 2), "image units"
    return Difference(mean, se, units, two_sided_p(mean, se, units - 1)), word


def cross_backend_differences(cur: pd.DataFrame) -> dict[tuple, tuple]:
    """(scene, backend, method, params) -> (a row of the group, its Difference from the
    cross-reference backend's mean, what its `seeds` count) for every group of another backend
    that has one."""
    ok = cur[cur.status == "ok"]
    if ok.empty or "xref.rel_mean_error" not in ok:
        return {}
    found = {}
    for group, g in ok.groupby(["scene", "backend", "method", "params"]):
        scene, backend, method, params = group
        if backend == CROSS_BACKEND:
            continue
        base = ok[(ok.scene == scene) & (ok.backend == CROSS_BACKEND) & (ok.method == method) & (ok.params == params)]
        d = _seed_differences(g, base)
        if d is not None:
            found[group] = (g.iloc[0], *d)
    return found


def cross_backend_disagreements(cur: pd.DataFrame, t: Thresholds) -> list[tuple]:
    """(a row of the group, its Difference, what its `seeds` count, p of "within the margin",
    BH q) for every (scene, backend, method, params) whose mean differs from the
    cross-reference backend's significantly beyond t.xref_margin."""
    tests = [(*x, beyond_margin_p(x[1], t.xref_margin)) for x in cross_backend_differences(cur).values()]
    q = bh_adjusted([x[-1] for x in tests])
    return [(*x, qv) for x, qv in zip(tests, q) if qv <= t.xref_fdr]


def compare(store, run_id: int, baseline_id: int | None, t: Thresholds) -> list[Regression]:
    cur = _jobs_with_metrics(store, run_id)
    found: list[Regression] = []

    def add(kind, row, message, metric=None, before=None, after=None, threshold=None):
        found.append(
            Regression(
                kind,
                f"{_label(row)}: {message}",
                row["key"],
                row["scene"],
                row["backend"],
                row["method"],
                row["params"],
                int(row["seed"]),
                metric,
                before,
                after,
                threshold,
            )
        )

    for _, row in cur.iterrows():  # no baseline needed for these two
        if row["status"] == "ok" and _finite(_get(row, "metrics_failed")):
            add("metrics_failed", row, "metrics could not be computed", "metrics_failed")
    base = _jobs_with_metrics(store, baseline_id) if baseline_id is not None else None
    # the same group's difference in the baseline: the card's "before" (None: no baseline, or
    # the group was not there)
    before_xref = cross_backend_differences(base) if base is not None else {}
    for row, d, units, p, q in cross_backend_disagreements(cur, t):
        then = before_xref.get((row["scene"], row["backend"], row["method"], row["params"]))
        add(
            "cross_backend",
            row,
            f"whole-image mean differs from {CROSS_BACKEND}'s by {d.describe(units=units)} "
            f"(beyond ±{t.xref_margin:.1%}: p = {p:.2g}, BH q = {q:.2g})"
            + (f"; in run {baseline_id} {then[1].describe(units=then[2])}" if then is not None else ""),
            "xref.rel_mean_error",
            then[1].mean if then is not None else None,
            d.mean,
            t.xref_margin,
        )
    if base is None:
        return found
    skip_cols = set(store.jobs(baseline_id).columns) | {"job_key", "metrics_failed"}
    metric_names = [c for c in base.columns if c not in skip_cols]
    now_by_id = {tuple(r[c] for c in IDENTITY): r for _, r in cur.iterrows()}
    for _, b in base.iterrows():
        if b["status"] != "ok":
            continue
        row = now_by_id.get(tuple(b[c] for c in IDENTITY))
        if row is None:
            continue  # the spec is the same, so only a lost scene does this: a run problem
        if row["status"] != "ok":
            add("job_failed", row, f"was ok in run {baseline_id}, now {row['status']}: {row['reason']}")
            continue
        for name in metric_names:
            before, after = _get(b, name), _get(row, name)
            if before is not None and after is None:
                add("nan", row, f"{name} was {before:.4g} in run {baseline_id}, now NaN or missing", name, before)
        before, after = _get(b, "rmspe"), _get(row, "rmspe")
        if before and after is not None and (after - before) / before > t.rmspe_rel:
            add(
                "rmspe",
                row,
                f"rmspe {before:.4f} -> {after:.4f} (+{(after - before) / before:.0%}, threshold {t.rmspe_rel:.0%})",
                "rmspe",
                before,
                after,
                t.rmspe_rel,
            )
        before, after = _get(b, "ms_frame"), _get(row, "ms_frame")
        if (
            before
            and after is not None
            and (after - before) / before > t.ms_frame_rel
            and after - before > t.ms_frame_min_ms
        ):
            add(
                "ms_frame",
                row,
                f"ms_frame {before:.2f} -> {after:.2f} (+{(after - before) / before:.0%}, "
                f"threshold {t.ms_frame_rel:.0%})",
                "ms_frame",
                before,
                after,
                t.ms_frame_rel,
            )
    return found


def check(store, run_id: int, t: Thresholds) -> tuple[int | None, list[Regression]]:
    """Compare run_id with its baseline, store what was found (replacing an earlier check)."""
    baseline = baseline_run(store, run_id)
    found = compare(store, run_id, baseline, t)
    store.record_regressions(run_id, baseline, [r.to_row() for r in found])
    return baseline, found
