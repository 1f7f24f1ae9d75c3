"""CPU a frame of the batch's per-frame metrics (evaluate.image_metrics: relative mean error,
RMSPE, per-channel RMSPE, colour leak; no FLIP) on a finished batch's colour_leak frames: 24
Embree method jobs against their reference, three passes, in the tree on PYTHONPATH.

    OMP_NUM_THREADS=1 PYTHONPATH=$PWD .venv/bin/python bench/score_frame_cpu.py BATCH_STORE"""

from __future__ import annotations

import os
import sqlite3
import sys
import time

from core.exr import read_exr
from pipeline.batch.evaluate import image_metrics
from renderers.base import RenderResult


def main(store: str) -> None:
    db = sqlite3.connect(store)
    where = "scene = 'colour_leak' and backend = 'embree' and run_id = 1"
    (ref_out,) = db.execute(f"select out from jobs where {where} and method = 'reference'").fetchone()
    outs = [
        r[0] for r in db.execute(f"select out from jobs where {where} and method != 'reference' order by key limit 24")
    ]
    ref = [read_exr(f).rgb for f in RenderResult.load(ref_out).frames]
    frames = [read_exr(f).rgb for o in outs for f in RenderResult.load(o).frames]
    passes = []
    for _ in range(3):
        start = time.process_time()
        for k, img in enumerate(frames):
            image_metrics(img, ref[min(k % 4, len(ref) - 1)], leak=True, with_flip=False)
        passes.append((time.process_time() - start) / len(frames) * 1e3)
    print(
        f"{len(frames)} frames, CPU ms a frame: {' '.join(f'{x:.2f}' for x in passes)} (load {os.getloadavg()[0]:.1f})"
    )


if __name__ == "__main__":
    main(*sys.argv[1:])
