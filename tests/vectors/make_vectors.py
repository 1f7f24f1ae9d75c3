"""Writes tests/vectors/resampling.json: reservoir updates with given targets and random numbers
and their expected results, computed by renderers/resampling.py (the readable algebra). The
hand-made cases at the top say in `why` what they pin. Run: .venv/bin/python tests/vectors/make_vectors.py"""

from __future__ import annotations

import json
import random
import sys
from dataclasses import asdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from renderers.resampling import Reservoir, resample, select_initial  # noqa: E402

HAND = [
    # (why, candidates, targets, mis, combine, uniforms)
    (
        "two equal candidates under balance: each m = 1/2; u0 < 1 takes 0, u1 = 0.6 >= 1/2 keeps it",
        [Reservoir(0, 2.0, 1, 1.0), Reservoir(1, 2.0, 1, 0.0)],
        [[1, 1], [1, 1]],
        "balance",
        "wis",
        [0.1, 0.6],
    ),
    (
        "0/0: every weight zero gives an empty reservoir that keeps the summed M",
        [Reservoir(0, 0.0, 3, 1.0), Reservoir(1, 1.0, 2, 1.0)],
        [[0, 0], [0, 0]],
        "balance",
        "wis",
        [0.5, 0.5],
    ),
    (
        "p_hat = 0 at the current pixel for the neighbour's sample: it cannot be chosen",
        [Reservoir(0, 1.0, 1, 0.25), Reservoir(1, 5.0, 20, 1.0)],
        [[2, 2], [0, 3]],
        "balance",
        "wis",
        [0.9, 0.0],
    ),
    (
        "wyman2021 keeps the selected candidate's binary visibility, not the average",
        [Reservoir(0, 1.0, 1, 1.0), Reservoir(1, 1.0, 1, 0.0)],
        [[1, 1], [1, 1]],
        "balance",
        "selected",
        [0.0, 0.2],
    ),
    (
        "1/M ignores the targets: m = M_i / sum M",
        [Reservoir(0, 1.0, 1, 1.0), Reservoir(1, 1.0, 3, 0.5)],
        [[1, 0], [2, 1]],
        "1/M",
        "wis",
        [0.0, 0.99],
    ),
    (
        "pairwise with one neighbour equals balance",
        [Reservoir(0, 1.5, 4, 0.3), Reservoir(1, 0.7, 2, 0.9)],
        [[1.2, 0.4], [0.8, 2.0]],
        "pairwise",
        "wis",
        [0.3, 0.3],
    ),
]


def case(why, c, p, mis, combine, u):
    selected, out = resample(c, p, mis, combine, u)
    return {
        "kind": "resample",
        "why": why,
        "mis": mis,
        "combine": combine,
        "candidates": [asdict(r) for r in c],
        "targets": p,
        "random": u,
        "expected": {"selected": selected, **{k: v for k, v in asdict(out).items() if k != "age"}},
    }


def main() -> None:
    rng = random.Random(20240728)
    cases = [case(*h) for h in HAND]
    for n in (2, 3, 5, 9):
        for mis in ("balance", "pairwise", "1/M"):
            for combine in ("wis", "selected"):
                c = [
                    Reservoir(
                        i if rng.random() > 0.15 else -1,
                        rng.uniform(0, 3) if rng.random() > 0.1 else 0.0,
                        float(rng.choice([1, 2, 5, 20])),
                        rng.choice([0.0, 1.0, rng.random()]),
                        (rng.random(), rng.random(), rng.random()),
                    )
                    for i in range(n)
                ]
                p = [[rng.uniform(0, 2) if rng.random() > 0.1 else 0.0 for _ in range(n)] for _ in range(n)]
                u = [rng.random() for _ in range(n)]
                cases.append(case(f"random {n} candidates", c, p, mis, combine, u))
    for m in (1, 4, 8, 32):
        ph = [rng.uniform(0, 2) if rng.random() > 0.2 else 0.0 for _ in range(m)]
        ps = [rng.uniform(0.01, 1) if rng.random() > 0.05 else 0.0 for _ in range(m)]
        u = [rng.random() for _ in range(m)]
        r = select_initial(ph, ps, u)
        cases.append(
            {
                "kind": "initial",
                "why": f"initial RIS over {m} candidates",
                "p_hat": ph,
                "p_src": ps,
                "random": u,
                "expected": {"selected": r.selected, "weight_sum": r.weight_sum, "W": r.W},
            }
        )
    out = Path(__file__).with_name("resampling.json")
    out.write_text(json.dumps({"format": "visreuse-vectors", "version": 1, "cases": cases}, indent=1) + "\n")
    print(f"{len(cases)} cases -> {out}")


if __name__ == "__main__":
    main()
