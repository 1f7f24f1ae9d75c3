"""A two-stage design for the verdicts: the spec's seeds first; then, for every verdict the first
stage left undecided (?), the spec's `[sequential] seeds` as well for the jobs that verdict reads
(its `needs`: the methods of its claim, restir where it is the luminance baseline, both backends'
methods of an agreement verdict), on `[sequential] backends` (default every backend; a verdict
that reads a backend outside them gets no second stage), up to that budget; the report decides
every verdict on all the seeds its groups have.

Error rate: each verdict is looked at twice (after stage 1, which fixes the decided ones, and
after stage 2 on all seeds), each look at ALPHA / 2 (Benjamini-Hochberg's FDR q / 2 over the
matrix), so by the union bound a claim's chance of a wrong ✓ or ✗ over both looks is at most
ALPHA, and the matrix's false discovery rate at most q. One-stage runs decide at ALPHA.
"""

from __future__ import annotations

import json

from pipeline.analysis.significance import ALPHA
from pipeline.analysis.verdicts import CROSS_REFERENCE, per_seed_rows, verdicts


def is_two_stage(spec_raw: dict) -> bool:
    return bool((spec_raw or {}).get("sequential", {}).get("seeds"))


def verdict_alpha(spec_raw: dict) -> float:
    """The level of each look: ALPHA / 2 in a two-stage run, else ALPHA."""
    return ALPHA / 2 if is_two_stage(spec_raw) else ALPHA


def design_note(spec_raw: dict) -> str:
    if not is_two_stage(spec_raw):
        return f"One stage: every verdict decided once at {ALPHA:.0%}."
    extra = len(spec_raw["sequential"]["seeds"])
    return (
        f"Two stages: verdicts the first seeds left undecided got up to {extra} more; each look at "
        f"{ALPHA / 2:.1%} (BH FDR {ALPHA / 2:.1%}), so a verdict's error over both is at most {ALPHA:.0%}."
    )


def undecided_needs(
    store, run_id: int, default_params: str, cross_reference: str = CROSS_REFERENCE, backends=None
) -> set[tuple[str, str, str, str]]:
    """(scene, backend, params JSON, method) of every job group an undecided ('?') verdict reads
    at the first look; a verdict that reads a backend outside `backends` (None: every backend)
    is left out, as more seeds on one side of a pair would not reach it."""
    jobs = store.jobs(run_id).rename(columns={"key": "job_key"})
    wide = store.metrics_wide(run_id)
    if not wide.empty:
        jobs = jobs.merge(
            wide.drop(columns=[c for c in ("scene", "backend", "method", "params", "seed") if c in wide]),
            on="job_key",
            how="left",
        )
    rows = per_seed_rows(jobs, store.scenes(run_id))
    found = verdicts(rows, default_params, lambda p: p, alpha=ALPHA / 2, cross_reference=cross_reference)
    out: set[tuple[str, str, str, str]] = set()
    for v in found:
        needs = {tuple(n) for n in v["needs"]}
        if v["ok"] is None and (backends is None or all(n[1] in backends for n in needs)):
            out |= needs
    return out


def stage_two(spec, planned: list, store, run_id: int, expand_stage) -> list:
    """The second stage's jobs: `expand_stage(seeds)` expands the spec with other seeds (the
    caller's jobs.expand); kept are the jobs an undecided verdict reads, on the stage's backends.
    Their references are the first stage's (same key), so none is rendered again."""
    if not spec.sequential_seeds:
        return []
    from core.params import parse_sets

    default = json.dumps(parse_sets({}), sort_keys=True)
    backends = spec.sequential_backends
    wanted = undecided_needs(store, run_id, default, spec.cross_reference, backends)
    if not wanted:
        return []
    done = {p.key for p in planned}
    out = []
    for p in expand_stage(spec.sequential_seeds):
        job = (p.scene.name, p.job.backend, json.dumps(p.job.params, sort_keys=True), p.job.method)
        if p.is_reference or p.key in done or job not in wanted:
            continue
        out.append(p)
    return out
