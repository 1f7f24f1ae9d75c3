"""`visreuse run` end to end on real renders with the Embree backend: tiny scenes, a few
frames. The Embree binary is part of the set-up: without it these tests fail, not skip."""

import contextlib
import io
from pathlib import Path

import pytest
from render_helpers import embree

from pipeline import cli
from pipeline.store import Store


@pytest.fixture(autouse=True)
def _embree_built():
    embree()


SPEC = """
scenes = ["moving_occluder", "colour_leak"]
backends = ["embree"]
methods = ["restir", "tokuyoshi2024", "tokuyoshi2024-rgb"]
seeds = [0, 1]
frames = 4
resolution = [48, 27]
[reference]
spp = 512   # the colour-leak mask is chosen on the reference: it must not be noise
"""


def visreuse(*argv) -> tuple[int, str]:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        rc = cli.main(list(argv))
    return rc, out.getvalue()


def test_run_report_and_cache(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    store = tmp_path / "s.sqlite"
    rc, out = visreuse("run", str(spec), "--store", str(store), "--out", str(tmp_path), "--no-progress")
    assert rc == 0
    index = Path(out.strip().splitlines()[-1])  # the report path is printed last
    assert index.name == "index.html" and index.is_file()
    with Store(store) as st:
        run = st.latest_run()
        jobs = st.jobs(run)
        assert len(jobs) == 2 + 2 * 3 * 2 and (jobs.status == "ok").all()
        w = st.metrics_wide(run)
        m = w[w.method != "reference"]
        assert m.rmspe.notna().all() and m.ms_frame.notna().all()
        assert m[m.seed == m.seed.min()].flip.notna().all()  # FLIP on a group's lowest seed (run.flip_jobs)
        assert m.rays_per_pixel.gt(0).all()
        assert m[m.scene == "moving_occluder"].temporal_delay.notna().all()
        leak = m[m.scene == "colour_leak"]
        assert leak.leak.notna().all() and leak["bv.check"].dropna().lt(1e-9).all()
        # docs/spec.md: tokuyoshi2024-rgb keeps tokuyoshi2024's luminance and reduces the colour leak
        by = leak.groupby("method")[["leak", "rel_mean_error"]].mean()
        assert by.loc["tokuyoshi2024-rgb", "leak"] < by.loc["tokuyoshi2024", "leak"]
        assert st.scenes(run).plan_text.str.contains("effect plan").all()
    html = index.read_text()
    assert "moving_occluder" in html and "colour_leak" in html
    rc, out = visreuse("run", str(spec), "--store", str(store), "--out", str(tmp_path), "--no-progress")
    with Store(store) as st:
        assert st.jobs(st.latest_run()).cached.all()  # nothing re-rendered
    rc, out = visreuse("report", "1", "--store", str(store), "--out", str(tmp_path / "again"))
    assert rc == 0 and Path(out.strip()).is_file()
