"""The MIS question (issue 14 item 5): tokuyoshi2024's luminance bias and RMSPE for each MIS
mode (balance, pairwise, 1/M) and schedule (spatial, fraction, age) at the 1080p-equivalent
spatial radius (the default, scaled with the width: core/params.py), on colour_leak.

Bias: tokuyoshi2024's whole-image luminance of the last frame over restir's (defaults, unbiased)
for the same seed, less 1, mean over seeds with its 95% interval and the effect 80% power finds
(the verdicts' statistics, pipeline/analysis/significance.py). RMSPE: against a 1024-spp
reference, mean over seeds. Prints a markdown table.

    OMP_WAIT_POLICY=passive .venv/bin/python bench/mis_question.py [--res 160x90] [--seeds 16]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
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


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scene", default="colour_leak")
    ap.add_argument("--res", default="160x90")
    ap.add_argument("--seeds", type=int, default=16)
    ap.add_argument("--frames", type=int, default=6)
    args = ap.parse_args()
    res = tuple(int(v) for v in args.res.split("x"))
    embree, root = get("embree"), Path(tempfile.mkdtemp(prefix="mis-question-"))

    def last(method, seed, sets, frames=args.frames, spp=64):
        out = root / f"{method}-{seed}-{len(list(root.iterdir()))}"
        job = attach_interchange(
            Job(
                scene=str(resolve(args.scene)),
                backend="embree",
                method=method,
                out=str(out),
                params=sets,
                seed=seed,
                frames=frames,
                spp=spp,
                resolution=res,
            )
        )
        return read_exr(embree.render(job).frames[-1]).rgb.astype(np.float64)

    ref = last("reference", 1000, {}, frames=1, spp=1024)
    seeds = range(args.seeds)
    base = {s: luminance(last("restir", s, {})).sum() for s in seeds}
    print(f"{args.scene} at {res[0]}x{res[1]}, {args.frames} frames, {args.seeds} seeds (Embree)\n")
    print("| MIS | schedule | tokuyoshi2024 - restir (luminance) | 95% CI | detectable (80%) | RMSPE |")
    print("|---|---|---|---|---|---|")
    for mis in MIS:
        for name, sched in SCHEDULES.items():
            sets = {"mis": mis, **sched}
            images = {s: last("tokuyoshi2024", s, sets) for s in seeds}
            d = one_sample({s: luminance(img).sum() / base[s] - 1 for s, img in images.items()})
            lo, hi = d.interval()
            err = np.mean([rmspe(img, ref) for img in images.values()])
            print(
                f"| {mis} | {name} | {100 * d.mean:+.2f}% | [{100 * lo:+.2f}, {100 * hi:+.2f}] | "
                f"±{100 * d.mde():.2f}% | {100 * err:.1f}% |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
