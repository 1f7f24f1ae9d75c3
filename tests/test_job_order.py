"""The order a batch renders its jobs in: seed-major, the methods compared in time adjacent, the
method order rotating with the seed (pipeline/batch/jobs.py seed_major), and chunks that do not
cut one seed's jobs apart (executor.chunks)."""

import json

from pipeline.batch import spec as spec_mod
from pipeline.batch.executor import chunks
from pipeline.batch.jobs import expand, seed_major

SPEC = """
scenes = ["cornell"]
backends = ["embree"]
methods = ["restir", "wyman2021", "tokuyoshi2024"]
seeds = [0, 1, 2, 3]
frames = 2
resolution = [24, 16]
[reference]
spp = 16
[sweeps.fraction]
methods = ["wyman2021", "tokuyoshi2024"]
rays = ["fraction"]
spatial_fraction = [0.25]
"""


def test_seed_major_rotates_the_methods_each_seed():
    a, b = {"p": 1}, {"p": 2}
    order = seed_major(["x", "y"], {"x": [a, b], "y": [a]}, [5, 6, 7])
    assert order == [
        ("x", a, 5),
        ("y", a, 5),
        ("x", b, 5),
        ("y", a, 6),
        ("x", a, 6),
        ("x", b, 6),
        ("x", a, 7),
        ("y", a, 7),
        ("x", b, 7),
    ]


def test_expand_puts_the_jobs_compared_in_time_next_to_each_other(tmp_path):
    jobs, problems = expand(spec_mod.loads(SPEC), tmp_path)
    assert not problems and jobs[0].is_reference
    methods = jobs[1:]
    rows = [(p.job.seed, json.dumps(p.job.params, sort_keys=True), p.job.method) for p in methods]
    # Every (seed, params) group is one contiguous run of jobs, the seeds in the spec's order.
    groups = [(s, params) for s, params, _ in rows]
    runs = [g for i, g in enumerate(groups) if i == 0 or g != groups[i - 1]]
    assert len(runs) == len(set(runs)) == 4 * 2
    assert [s for s, _ in runs] == [0, 0, 1, 1, 2, 2, 3, 3]
    # The default parameters' methods, in each seed's order: rotated by one a seed.
    firsts = [[m for s, params, m in rows if s == seed][:3] for seed in range(4)]
    assert firsts == [
        ["restir", "wyman2021", "tokuyoshi2024"],
        ["wyman2021", "tokuyoshi2024", "restir"],
        ["tokuyoshi2024", "restir", "wyman2021"],
        ["restir", "wyman2021", "tokuyoshi2024"],
    ]
    assert len(methods) == 4 * (3 + 2)


def test_chunks_do_not_split_a_seed(tmp_path):
    jobs, _ = expand(spec_mod.loads(SPEC), tmp_path)
    cut = chunks(jobs, size=12)  # 5 jobs a seed: a plain cut at 12 would split seed 2's
    assert [len(c) for c in cut] == [1, 10, 10]
    for c in cut[1:]:
        seeds = [p.job.seed for p in c]
        assert seeds == sorted(seeds) and len(seeds) == 5 * len(set(seeds))
    # A seed longer than a chunk is still cut at the size.
    assert [len(c) for c in chunks(jobs, size=3)] == [1] + [3, 2] * 4
