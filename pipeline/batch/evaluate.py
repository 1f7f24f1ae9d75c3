"""Score finished renders against the reference of the same scene, backend, resolution and
frames, and write the numbers to the store.

Per frame: RMSPE (luminance and per channel), the share of its squared error in the top 0.01%
of pixels and the RMSPE without them (pipeline/metrics/fireflies.py), relative mean error, FLIP,
and colour leak where the plan asks for it. Per job (frame NULL): the mean of the per-frame values over the steady
frames (frame 0 left out when there are more: the temporal history is empty there), the
timings, the temporal delay on animated scenes, and `xref.rmspe` against the cross-reference
backend's reference (the spec's `cross_reference`, embree by default) for the other backends
(cross-backend consistency). Every metric is computed only where the scene's plan lists it. Per seed group (on the lowest seed's job):
the bias/variance split `bv.*`, and on scenes whose plan measures colour leak the colour part of
the bias `bv.colour_bias` (pipeline/metrics/colour_bias.py: it sees leak where the leak mask is
empty, e.g. white light and coloured walls under VPLs). Where the spec's [denoise] asks, a method
job's chosen frames are denoised and scored the same way again as `denoised.*`
(pipeline/denoise/scoring.py).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from concurrent.futures import ThreadPoolExecutor
from functools import partial
from typing import Any

import numpy as np

from core.exr import read_exr
from core.rec709 import luminance
from pipeline.analysis.cross_reference import DEFAULT
from pipeline.analysis.image_difference import mean_difference
from pipeline.denoise import oidn_filter
from pipeline.denoise.scoring import denoised_rows
from pipeline.denoise.settings import DenoiseSettings
from pipeline.metrics.bias_variance import bias_variance
from pipeline.metrics.colour_bias import colour_bias
from pipeline.metrics.colour_leak import colour_leak
from pipeline.metrics.fireflies import fireflies
from pipeline.metrics.flip import flip
from pipeline.metrics.kept import Kept
from pipeline.metrics.rmspe import relative_mean_error_of_luminance, rmspe, rmspe_channels, rmspe_plane
from pipeline.metrics.temporal_delay import temporal_delay
from pipeline.metrics.timing import rays_per_shaded_pixel, timing_summary
from renderers.base import RenderResult

from .executor import Outcome

CROSS_REFERENCE_BACKEND = DEFAULT  # the spec's default cross_reference
LAST_FRAMES_BYTES = 768 << 20  # the default batch's 780 method jobs at 320x180: 540 MB


def _exrs(outcome: Outcome) -> list:
    """The job's frames: those its recording or verification decoded (Outcome.frames), else read."""
    if outcome.frames is not None:
        return outcome.frames
    return [read_exr(f) for f in RenderResult.load(outcome.planned.job.out).frames]


def _frames(outcome: Outcome) -> list[np.ndarray]:
    return [f.rgb for f in _exrs(outcome)]


class _References:
    """The frames of the last references (and cross-references) read, kept: every job of a
    scene and backend is scored against the same ones, which were read again for each job."""

    def __init__(self, size: int = 12):
        self._kept = Kept(items=size)

    def exrs(self, outcome: Outcome) -> list:
        return self._kept.get(outcome.planned.key, lambda: _exrs(outcome))

    def frames(self, outcome: Outcome) -> list[np.ndarray]:
        return [f.rgb for f in self.exrs(outcome)]


def _against_cross_reference(own: list, cross: list) -> dict[str, float]:
    """The last frame's whole-image mean against the cross-reference backend's reference, with a
    standard error from the images' variance (pipeline/analysis/image_difference.py): what
    nightly's cross-backend check compares between backends, seed by seed. own, cross: the
    frames (core.exr.Frame) of the job and of the cross-reference."""
    last, x = own[-1], frame_of(cross, len(own) - 1)
    d = mean_difference(last.rgb, x.rgb, last.var, x.var)
    return {"xref.rel_mean_error": d.mean, "xref.rel_mean_error_se": d.stderr, "xref.units": float(d.seeds)}


def wants(scene, metric: str) -> bool:
    # With no plan metrics at all (a plan that does not list them) compute everything.
    return not scene.metrics or metric in scene.metrics


def image_metrics(
    image: np.ndarray, reference: np.ndarray, leak: bool, with_flip: bool = True, with_rmspe: bool = True
) -> dict[str, float]:
    li, lr = luminance(image), luminance(reference)  # rmspe's and relative_mean_error's, once
    out = {"rel_mean_error": relative_mean_error_of_luminance(li, lr)}
    if with_rmspe:
        out["rmspe"] = rmspe_plane(li, lr)
        out |= fireflies(li, lr)
        out.update({f"rmspe.{c}": v for c, v in rmspe_channels(image, reference).items()})
    if with_flip:
        out["flip"] = flip(image, reference)
    if leak:
        for k, v in colour_leak(image, reference).items():
            name, _, channel = k.rpartition("_") if k[-2:] in ("_R", "_G", "_B") else (k, "", "")
            out[f"{name}.{channel}" if channel else k] = v
    return out


def _is_ray_count(key: str) -> bool:
    """rays_per_pixel and its kin are the plan's `rays_per_pixel` metric; ms and rays/s are `time`."""
    return key.startswith("rays_per_") and key != "rays_per_s"


def _finite_mean(values) -> float:
    finite = [v for v in values if np.isfinite(v)]
    return float(np.mean(finite)) if finite else float("nan")


def frame_of(frames: list, f: int):
    """Frame f of a sequence, or its last frame: a static scene's reference has one frame."""
    return frames[min(f, len(frames) - 1)]


def steady(frames: list) -> list:
    return frames[1:] if len(frames) > 1 else frames


def _done_with_frames(args: tuple) -> None:
    """A scored job's own frames are not needed again (a reference's stay in _References): the
    outcomes live on to the manifest, their frames need not."""
    if args and isinstance(args[0], Outcome):
        args[0].frames = None


Row = tuple[dict[str, float], "int | None"]  # metric values and their frame (None: the whole job)


class Evaluator:
    """Scores outcomes as they are added (add, add_many), seed groups at finish(). The scoring
    of the jobs added together runs in `threads` threads (numpy, OpenImageIO and FLIP release
    the GIL): run_batch adds them between chunks, when no render shares the cores. The values
    do not depend on it: each job's are computed alone and written in the order added."""

    def __init__(
        self,
        store,
        run_id: int,
        cross_reference: str = CROSS_REFERENCE_BACKEND,
        flip_job: Callable | None = None,
        threads: int | None = None,
        denoise: DenoiseSettings | None = None,
    ):
        self.store, self.run_id = store, run_id
        self.cross_reference = cross_reference
        self.flip_job = flip_job or (lambda p: True)  # which method jobs get FLIP (run.flip_jobs)
        self.references: dict[str | None, Outcome] = {}  # key -> ok reference outcome
        self.cross: dict[tuple, Outcome] = {}  # (scene, resolution) -> cross-reference
        self.waiting: list[Outcome] = []  # method jobs whose reference is not done yet
        self.groups: dict[tuple, list[Outcome]] = {}
        self.errors: list[str] = []
        # What the run leaves out without failing: an optional part that is not installed.
        self.notes: list[str] = []
        # [denoise]: method jobs' frames denoised and scored again (pipeline/denoise/)
        self.denoise = denoise if denoise is not None and denoise.enabled else None
        if self.denoise is not None and not oidn_filter.available()[0]:
            self.notes.append(f"no frame denoised: {oidn_filter.available()[1]}")
            self.denoise = None
        self.read = _References()
        # Each method job's last frame, kept from its scoring for the seed groups' bias/variance
        # at finish (which read every one again), up to LAST_FRAMES_BYTES (the oldest go first)
        self._last = Kept(max_bytes=LAST_FRAMES_BYTES, nbytes=lambda rgb: rgb.nbytes)
        self.threads = max(1, threads or os.cpu_count() or 1)
        self._pool: ThreadPoolExecutor | None = None

    def _xkey(self, p):
        # Not the frame count: a static scene's reference has one frame, its methods several.
        return (p.scene.name, tuple(p.job.resolution or ()))

    def add(self, outcome: Outcome) -> None:
        """Take one finished job; score whatever has become scorable."""
        self.add_many([outcome])

    def add_many(self, outcomes: list[Outcome]) -> None:
        """Take finished jobs; score whatever has become scorable, in threads."""
        for outcome in outcomes:
            if outcome.status != "ok":
                continue
            p = outcome.planned
            self.store.record_metrics(
                self.run_id,
                p.key,
                {
                    k: v
                    for k, v in timing_summary(outcome.record).items()
                    if wants(p.scene, "rays_per_pixel" if _is_ray_count(k) else "time")
                },
            )
            if p.is_reference:
                self.references[p.key] = outcome
                if p.job.backend == self.cross_reference:
                    self.cross[self._xkey(p)] = outcome
            else:
                self.groups.setdefault(p.group, []).append(outcome)
            self.waiting.append(outcome)
        self._drain()

    def _drain(self) -> None:
        still, tasks = [], []
        for o in self.waiting:
            p = o.planned
            ref = self.references.get(p.reference_key) if not p.is_reference else o
            xref_needed = p.job.backend != self.cross_reference and self._xkey(p) in self.cross
            if ref is None:
                still.append(o)
                continue
            tasks.append((p, self._score, (o, ref, self.cross.get(self._xkey(p)) if xref_needed else None)))
        self.waiting = still
        self._run(tasks)

    def _run(self, tasks: list) -> None:
        """Compute each (planned job, function, args) task's rows, in threads when there are
        several, and write them in the tasks' order; a task that raises fails that job's metrics
        (a broken image), not the batch."""
        results: Iterable[Callable[[], Any]]
        if len(tasks) > 1 and self.threads > 1:
            self._pool = self._pool or ThreadPoolExecutor(self.threads, thread_name_prefix="score")
            pending = [self._pool.submit(fn, *args) for _, fn, args in tasks]
            results = (f.result for f in pending)
        else:
            results = (partial(fn, *args) for _, fn, args in tasks)
        for (p, _, args), result in zip(tasks, results):
            try:
                rows = result()
            except Exception as e:
                msg = f"metrics of {p.scene.name}/{p.job.backend}/{p.job.method} seed {p.job.seed}: {type(e).__name__}: {e}"
                self.errors.append(msg)
                self.store.record_metrics(self.run_id, p.key, {"metrics_failed": 1.0})
                continue
            finally:
                _done_with_frames(args)
            self.store.record_metric_rows(self.run_id, p.key, rows)

    def _score(self, o: Outcome, ref: Outcome, xref: Outcome | None) -> list[Row]:
        """The rows of one job (o): against its reference (ref, o itself for a reference) and the
        cross-reference backend's reference (xref)."""
        p = o.planned
        rows: list[Row] = []
        ref_frames = self.read.frames(ref)
        exrs = None if o is ref else _exrs(o)
        frames = ref_frames if exrs is None else [f.rgb for f in exrs]
        whole: dict[str, list[float]] = {}
        if exrs is not None:
            if wants(p.scene, "bias_variance"):
                self._last.get(p.key, lambda: frames[-1])
            shaded = rays_per_shaded_pixel(o.record, [f.aux.get("M", np.zeros(1)) for f in exrs])
            if shaded is not None:
                whole["rays_per_shaded_pixel"] = [shaded]
            leak = wants(p.scene, "colour_leak")
            for f, img in enumerate(frames):
                # FLIP (what a viewer sees) on the last, most converged frame only, of the jobs
                # flip_job names: it costs ~1500x RMSPE at 320x180 (run.flip_jobs).
                values = image_metrics(
                    img,
                    frame_of(ref_frames, f),
                    leak,
                    with_flip=f == len(frames) - 1 and wants(p.scene, "flip") and self.flip_job(p),
                    with_rmspe=wants(p.scene, "rmspe"),
                )
                rows.append((values, f))
                if f >= 1 or len(frames) == 1:
                    for k, v in values.items():
                        whole.setdefault(k, []).append(v)
            if self.denoise is not None and self.denoise.applies(p.job.backend):
                rows += self._denoised(p, exrs, ref_frames, leak)
            if len(frames) >= 2 and p.scene.animated and wants(p.scene, "temporal_delay"):
                td = temporal_delay(frames, ref_frames)
                rows.append(
                    (
                        {
                            "temporal_delay": td["delay"],
                            "temporal_delay.subframe": td["delay_subframe"],
                            **{f"temporal_delay.cost{lag}": c for lag, c in enumerate(td["cost"])},
                        },
                        None,
                    )
                )
        if xref is not None and xref is not o:
            x = self.read.frames(xref)
            whole["xref.rmspe"] = [rmspe(a, frame_of(x, f)) for f, a in enumerate(frames)][
                1 if len(frames) > 1 else 0 :
            ]
        cross = xref if xref is not None else (ref if p.job.backend == CROSS_REFERENCE_BACKEND else None)
        if cross is not None and cross is not o:
            own = exrs if exrs is not None else self.read.exrs(o)
            whole |= {k: [v] for k, v in _against_cross_reference(own, self.read.exrs(cross)).items()}
        rows.append(({k: _finite_mean(v) for k, v in whole.items()}, None))
        return rows

    def _denoised(self, p, exrs: list, ref_frames: list, leak: bool) -> list[Row]:
        """The rows of the job's denoised frames (pipeline/denoise/scoring.py), scored as its raw
        frames are; a frame that cannot be denoised is a problem of the run, its raw rows stay."""
        assert self.denoise is not None
        last = len(exrs) - 1

        def metrics(img: np.ndarray, f: int) -> dict[str, float]:
            flip_it = f == last and wants(p.scene, "flip") and self.flip_job(p)
            return image_metrics(
                img, frame_of(ref_frames, f), leak, with_flip=flip_it, with_rmspe=wants(p.scene, "rmspe")
            )

        rows, error = denoised_rows(p.job.out, exrs, self.denoise, metrics)
        if error is not None:
            self.errors.append(f"denoising {p.scene.name}/{p.job.backend}/{p.job.method} seed {p.job.seed}: {error}")
        return rows

    def finish(self) -> None:
        """Score what waited for a reference that never came (as failed metrics), then the seed groups."""
        orphans: dict[str, int] = {}
        for o in self.waiting:
            name = f"{o.planned.scene.name}/{o.planned.job.backend}/{o.planned.job.method}"
            orphans[name] = orphans.get(name, 0) + 1
        for name, n in orphans.items():
            self.errors.append(f"{name}: {n} job(s) not scored: no reference (its reference job failed or was skipped)")
        for o in self.waiting:
            o.frames = None
        self.waiting = []
        tasks = []
        for group in self.groups.values():
            p = min(group, key=lambda o: o.planned.job.seed).planned
            ref = self.references.get(p.reference_key)
            if ref is not None and wants(p.scene, "bias_variance"):
                tasks.append((p, self._bias_variance, (group, ref)))
        self._run(tasks)
        self._last = Kept(max_bytes=LAST_FRAMES_BYTES, nbytes=lambda rgb: rgb.nbytes)  # done with them
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def _last_frame(self, o: Outcome) -> np.ndarray:
        return self._last.get(o.planned.key, lambda: read_exr(RenderResult.load(o.planned.job.out).frames[-1]).rgb)

    def _bias_variance(self, group: list[Outcome], ref: Outcome) -> list[Row]:
        first = min(group, key=lambda o: o.planned.job.seed)
        ref_frame = self.read.exrs(ref)[-1]  # rgb and its variance
        ref_last = ref_frame.rgb
        if len(group) >= 2:  # across seeds, at the last (most converged) frame
            samples = [self._last_frame(o) for o in group]
            reference, source = ref_last, "seeds"
        elif not first.planned.scene.animated and first.planned.job.frames and first.planned.job.frames >= 3:
            samples, reference = steady(_frames(first)), ref_last  # frames of a static scene
            source = "frames"
        else:
            return []
        bv = bias_variance(samples, reference)
        values = {f"bv.{k}": v for k, v in bv.items()} | {"bv.from_seeds": float(source == "seeds")}
        if source == "seeds" and wants(first.planned.scene, "colour_leak"):
            cb = colour_bias(samples, reference, ref_frame.var)
            values |= {"bv.colour_bias": cb["colour_bias"], "bv.colour_bias_floor": cb["noise_floor"]}
        return [(values, None)]
