"""The end-of-run time split (pipeline/batch/phases.py) with several workers: the workers' parts
are stored as sums, and the printout divides them by the worker count, so the render share of
a batch whose two workers rendered side by side the whole time reads 100 %, not 200 %."""

import re

import pytest

from pipeline.batch.phases import Phases, lines


def _phases(workers: int) -> dict[str, float]:
    p = Phases()
    p.add("plan", 1.0)
    p.add("render", 10.0)
    p.add("score", 1.0)
    # every worker busy for the whole render phase: 9 s in the renderer and 0.5 s recording each
    out = p.finish(render_s=9.0 * workers, job_s=10.0 * workers, recording_s=0.5 * workers, workers=workers)
    return out | {"total": 12.0}


@pytest.mark.parametrize("workers", [1, 2, 4])
def test_the_render_share_is_per_worker(workers):
    phases = _phases(workers)
    assert phases["in the renderer"] == 9.0 * workers  # stored: the sum over the workers
    assert phases["workers and store"] == 0.0  # the render phase less a worker's mean time on its jobs
    text = "\n".join(lines(phases, workers))
    share = re.search(r"render share \(([^)]*)\): (\d+)% of the batch", text)
    assert share and share.group(2) == "75"  # 9 s of 12 s, whatever the worker count
    assert ("per worker" in share.group(1)) == (workers > 1)
    assert re.search(r"phase   in the renderer\s+9\.0 s \(\s*75%\)", text)
    assert ("split per worker" in text) == (workers > 1)
