"""The MIS question (issue 14 item 5): tokuyoshi2024's luminance bias and RMSPE for each MIS
mode (balance, pairwise, 1/M) and schedule (spatial, fraction, age) at the 1080p-equivalent
spatial radius (the default, scaled with the width: core/params.py), on colour_leak.

Bias: per seed, tokuyoshi2024's whole-image luminance averaged over the steady frames (1..N-1:
frame 0 has no temporal history) over restir's (defaults, unbiased) for the same seed and
frames, less 1. Seeds are the unit (independent); the frames of one seed are not (temporal reuse
correlates them), so each seed gives one number, the mean over its frames, which still varies
less than one frame's. Mean over seeds with its 95% interval and the effect the test finds with
80% power (pipeline/analysis/significance.py). RMSPE: against a 1024-spp reference, mean over
seeds and steady frames. With spatial_k = 1 `pairwise` is the balance heuristic over two
candidates: its images are checked equal to balance's on the first two seeds, and then reused.
Prints a markdown table.

    OMP_WAIT_POLICY=passive .venv/bin/python bench/mis_question.py [--res 320x180] [--seeds 32] [--frames 6]
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from core.exr import read_exr
from core.rec709 import luminance
from pipeline.analysis.significance import one_sample
from pipeline.job_scene import attach_interchange
from pipeline.metrics.rmspe import rmspe
from pipeline.scenes_index import resolve
from renderers.base import Job
from renderers.registry import get

SCHEDULES = {"spatial": {}, "fraction": {"rays": "fraction", "spatial_fraction": 0.25}, "age": {"rays": "age"}}
MIS = ("balance", "pairwise", "1/M")


class Renders:
    """Embree renders of one scene at one size; each job's steady frames, then its folder removed."""

    def __init__(self, scene: str, res: tuple[int, int], frames: int):
        self.scene, self.res, self.frames = str(resolve(scene)), res, frames
        self.embree, self.root = get("embree"), Path(tempfile.mkdtemp(prefix="mis-question-"))
        self.count, self.rays = 0, float("nan")

    def steady(self, method: str, seed: int, sets: dict, frames: int | None = None, spp: int = 64) -> list[np.ndarray]:
        """The steady frames' images (frame 0 left out); the rays a pixel they traced in self.rays."""
        frames = frames or self.frames
        self.count += 1
        out = self.root / f"job-{self.count}"
        job = Job(
            scene=self.scene,
            backend="embree",
            method=method,
            out=str(out),
            params=sets,
            seed=seed,
            frames=frames,
            spp=spp,
            resolution=self.res,
        )
        result = self.embree.render(attach_interchange(job))
        images = [read_exr(f).rgb.astype(np.float64) for f in result.frames]
        timings = result.record.get("timings", [])
        self.rays = float(np.mean([t["rays_per_pixel"] for t in (timings[1:] if len(timings) > 1 else timings)]))
        shutil.rmtree(out, ignore_errors=True)
        return images[1:] if len(images) > 1 else images


def row(mis: str, name: str, d, err: float, rays: float) -> str:
    lo, hi = d.interval()
    return (
        f"| {mis} | {name} | {100 * d.mean:+.3f}% | [{100 * lo:+.3f}, {100 * hi:+.3f}] | "
        f"±{100 * d.mde():.3f}% | {100 * err:.1f}% | {rays:.2f} |"
    )


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scene", default="colour_leak")
    ap.add_argument("--res", default="320x180")
    ap.add_argument("--seeds", type=int, default=32)
    ap.add_argument("--frames", type=int, default=6)
    ap.add_argument("--mis", default=",".join(MIS), help="the MIS modes to run, comma-separated")
    args = ap.parse_args()
    modes = [m for m in args.mis.split(",") if m]
    if not modes or any(m not in MIS for m in modes):
        ap.error(f"--mis {args.mis}: expected some of {', '.join(MIS)}")
    res = tuple(int(v) for v in args.res.split("x"))
    renders, start = Renders(args.scene, res, args.frames), time.monotonic()
    ref = renders.steady("reference", 1000, {}, frames=1, spp=1024)[0]
    seeds = range(args.seeds)

    def mean_luminance(images):
        return float(np.mean([luminance(img).sum() for img in images]))

    base = {s: mean_luminance(renders.steady("restir", s, {})) for s in seeds}
    print(
        f"{args.scene} at {res[0]}x{res[1]}, {args.frames} frames (1..{args.frames - 1} scored), {args.seeds} seeds (Embree)\n"
    )
    print("| MIS | schedule | tokuyoshi2024 - restir (luminance) | 95% CI | detectable (80%) | RMSPE | rays/pixel |")
    print("|---|---|---|---|---|---|---|")
    done: dict[tuple[str, str], tuple] = {}
    for mis in modes:
        for name, sched in SCHEDULES.items():
            sets = {"mis": mis, **sched}
            reuse = mis == "pairwise" and ("balance", name) in done
            if reuse and _same_as_balance(renders, sets, {"mis": "balance", **sched}):
                d, err, rays = done[("balance", name)]
            else:
                ratio, errs, rays_seen = {}, [], []
                for s in seeds:
                    images = renders.steady("tokuyoshi2024", s, sets)
                    ratio[s] = mean_luminance(images) / base[s] - 1
                    errs += [rmspe(img, ref) for img in images]
                    rays_seen.append(renders.rays)
                d, err, rays = one_sample(ratio), float(np.mean(errs)), float(np.mean(rays_seen))
            done[(mis, name)] = (d, err, rays)
            print(row(mis, name, d, err, rays), flush=True)
    print(f"\n{renders.count} renders, {time.monotonic() - start:.0f} s wall")
    return 0


def _same_as_balance(renders: Renders, sets: dict, balance: dict) -> bool:
    """pairwise with spatial_k = 1 is balance over two candidates: the same pixels, seed 0 and 1."""
    return all(
        all(
            np.array_equal(a, b)
            for a, b in zip(renders.steady("tokuyoshi2024", s, sets), renders.steady("tokuyoshi2024", s, balance))
        )
        for s in (0, 1)
    )


if __name__ == "__main__":
    sys.exit(main())
