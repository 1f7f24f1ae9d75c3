"""Where a batch's wall time goes: one timer a phase, kept in the run's manifest and the store
(runs' phases) and printed at the end of `visreuse run`.

The phases add up to the run's wall time (`total`), except the split of `render`, whose parts
are indented in the printout:
- plan: the spec expanded into jobs (every scene loaded, its plan made) and the run recorded;
- render: the executor's wall time, less the scoring it did between chunks; its split:
  - in the renderer: the sum of every rendered job's frame timings (render.json), what the
    batch exists to do;
  - job recording: in the worker, a finished job's render.json, file sizes, pixel hashes (every
    frame read back) and the move into place;
  - renderer start-up and output: the rest of the workers' time on the jobs (the plugin and its
    binary started, the scene read, EXRs written and anything else outside the frame timings);
  - workers and store: the rest of the executor's wall time (processes spawned and their
    imports, outcomes sent back, jobs and timings written to the store);
- score: metrics of every job and seed group (EXRs read, RMSPE, colour leak, FLIP, bias/variance);
- stage two: deciding which verdicts need more seeds and planning them (its renders and
  scoring are in render and score);
- manifest: the reproducibility manifest;
- report: the HTML report (only where `visreuse run` builds it: outside run_batch's total).
The render share is in the renderer / total: what issue 13's overhead target counts. With
several workers (--jobs N) the workers' parts are summed over them (what is stored), so the
printout divides them by the worker count: each part and the render share are per worker (a
worker's mean), and workers and store is the render phase less a worker's mean time on its jobs.
"""

from __future__ import annotations

import time
from contextlib import contextmanager

ORDER = ("plan", "render", "score", "stage two", "manifest", "report")
RENDER_SPLIT = ("in the renderer", "job recording", "renderer start-up and output", "workers and store")


class Phases:
    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}
        self._start = time.perf_counter()

    @contextmanager
    def timing(self, name: str):
        start = time.perf_counter()
        try:
            yield
        finally:
            self.add(name, time.perf_counter() - start)

    def add(self, name: str, seconds: float) -> None:
        self.seconds[name] = self.seconds.get(name, 0.0) + seconds

    def finish(self, render_s: float, job_s: float, recording_s: float, workers: int = 1) -> dict[str, float]:
        """The phases so far with the render split and the total; render_s: in-renderer seconds
        (frame timings), job_s: the workers' seconds on the jobs, recording_s: of which recording,
        each summed over the `workers` that rendered side by side."""
        out = dict(self.seconds)
        between = out.pop("score (between chunks)", 0.0)
        out["render"] = out.get("render", 0.0) - between
        out["score"] = out.get("score", 0.0) + between
        out["in the renderer"] = render_s
        out["job recording"] = recording_s
        out["renderer start-up and output"] = max(0.0, job_s - recording_s - render_s)
        out["workers and store"] = max(0.0, out["render"] - job_s / max(1, workers))
        out["total"] = time.perf_counter() - self._start
        return out


def render_seconds(record: dict) -> float:
    """A job's in-renderer seconds: the sum of its frames' timings (render.json)."""
    return sum(t.get("ms", {}).get("total", 0.0) for t in record.get("timings", [])) / 1000


def lines(phases: dict[str, float], workers: int = 1) -> list[str]:
    """One line a phase with its share of the batch's wall time (`total`, run_batch's), then the
    render share; the report, outside that total, last with the total including it. With several
    workers the render split and the render share are per worker (the workers' sums / workers)."""
    total = phases.get("total") or float("nan")
    workers = max(1, workers)
    per = {
        part: phases[part] / (1 if part == "workers and store" else workers) for part in RENDER_SPLIT if part in phases
    }
    out = []
    for name in ORDER[:-1]:
        if name in phases:
            out.append(f"phase {name:<32} {phases[name]:8.1f} s ({phases[name] / total:4.0%})")
        if name == "render":
            if workers > 1 and per:
                out.append(f"phase   (split per worker: the {workers} workers' sums / {workers})")
            out += [f"phase   {part:<30} {s:8.1f} s ({s / total:4.0%})" for part, s in per.items()]
    out.append(f"phase {'total (the batch)':<32} {total:8.1f} s")
    if "report" in phases:
        out.append(f"phase {'report':<32} {phases['report']:8.1f} s")
        out.append(f"phase {'total with the report':<32} {total + phases['report']:8.1f} s")
    if "in the renderer" in phases:
        with_report = total + phases.get("report", 0.0)
        rendered = per["in the renderer"]
        how = "in the renderer / wall time" + (f", per worker of {workers}" if workers > 1 else "")
        out.append(
            f"render share ({how}): {rendered / total:.0%} of the batch"
            + (f", {rendered / with_report:.0%} with the report" if "report" in phases else "")
        )
    return out
