"""HDR-FLIP's time per map with flip-evaluator's libgomp spinning (OMP_WAIT_POLICY=ACTIVE, the
library's default) or sleeping (PASSIVE, what pipeline/metrics/flip_process.py sets in its FLIP processes
unless the environment says otherwise),
interleaved, each in a fresh interpreter since libgomp reads the policy when it loads:

    .venv/bin/python bench/flip_wait_policy.py [--repeats 3]"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SIZES = [(96, 54), (320, 180)]
CHILD = """
import sys, time
import numpy as np
from pipeline.metrics.flip import flip_map
w, h = int(sys.argv[1]), int(sys.argv[2])
rng = np.random.default_rng(0)
ref = rng.random((h, w, 3)).astype(np.float32)
img = ref * rng.uniform(0.8, 1.2, ref.shape).astype(np.float32)
flip_map(img, ref)  # the first call pays the thread start
times = []
for _ in range(5):
    t = time.perf_counter()
    flip_map(img, ref)
    times.append(time.perf_counter() - t)
print(sorted(times)[2])
"""


def once(policy: str, w: int, h: int) -> float:
    env = dict(os.environ, OMP_WAIT_POLICY=policy, PYTHONPATH=str(ROOT))
    r = subprocess.run(
        [sys.executable, "-c", CHILD, str(w), str(h)], env=env, capture_output=True, text=True, check=True
    )
    return float(r.stdout.strip())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    for w, h in SIZES:
        times: dict[str, list[float]] = {"ACTIVE": [], "PASSIVE": []}
        for _ in range(args.repeats):
            for policy in times:
                times[policy].append(once(policy, w, h))
        a, p = (statistics.median(times[k]) for k in ("ACTIVE", "PASSIVE"))
        print(f"{w}x{h}: ACTIVE {1000 * a:.0f} ms, PASSIVE {1000 * p:.0f} ms per map (medians), ratio {a / p:.2f}")


if __name__ == "__main__":
    main()
