"""The overview's matrices in a real browser window: the verdict matrix of the default batch's
shape (every bundled scene, Embree's 8 seeds and the other backends' 3, every method, the
rays_fraction sweep) fits a 1400 px window without scrolling the page, and in a narrower one
scrolls inside its own box with the claim column fixed. The scores are synthetic (no render:
only the matrix's shape matters), written to a real store and drawn by the real report."""

import json
import shutil

import numpy as np
import pytest
from chromium import CHROMIUM, dump_dom, status

from core.params import parse_sets
from pipeline.batch import spec as spec_mod
from pipeline.scenes_index import bundled
from pipeline.store import Store
from reports.build import build_report

METHODS = ["restir", "bitterli2020", "wyman2021", "tokuyoshi2024", "tokuyoshi2024-rgb", "tokuyoshi2024+bitterli2020"]
SEEDS = {"embree": range(8), "vulkan": range(3), "mitsuba": range(3)}
SWEEP = parse_sets({"rays": "fraction", "spatial_fraction": 0.25})


@pytest.fixture(scope="module")
def default_batch_report(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("layout")
    spec = spec_mod.load(None)  # the default batch's spec: what the overview's notes read
    rng = np.random.default_rng(0)
    with Store(tmp / "s.sqlite") as st:
        run = st.start_run(spec.raw | {"_source": spec.source}, {}, {})
        for path in bundled():
            scene = path.stem
            st.record_scene(run, scene, str(path), "h", scene == "moving_occluder", {}, "")
            for backend, seeds in SEEDS.items():
                sets = [(m, parse_sets({})) for m in METHODS]
                if backend == "embree":
                    sets += [("wyman2021", SWEEP), ("tokuyoshi2024", SWEEP)]
                for method, params in sets:
                    for seed in seeds:
                        key = f"{scene}-{backend}-{method}-{json.dumps(params, sort_keys=True)}-{seed}"
                        st.record_job(
                            run, key, scene=scene, backend=backend, method=method, params=params, seed=seed,
                            frames=4, status="ok",
                        )  # fmt: skip
                        rmspe = rng.uniform(0.3, 0.6)
                        st.record_metrics(
                            run,
                            key,
                            {
                                "rmspe": rmspe,
                                "rel_mean_error": rng.normal(0, 0.01),
                                "leak": rng.normal(0.02, 0.01),
                                "xref.rmspe": rmspe * rng.normal(1, 0.02),  # the agreement rows read these
                                "xref.rel_mean_error": rng.normal(0, 0.005),
                            },
                        )
        st.finish_run(run)
    return build_report(tmp / "s.sqlite", run, tmp / "report", sections=("overview",)), tmp


def _boxes(dom: str) -> list[tuple[int, int, int, int]]:
    """Each matrix box: (right edge, visible width, content width, the first column's offset
    from the box's left edge when scrolled to the far right)."""
    return [tuple(int(v) for v in box.split(":")) for box in status(dom)["matrix-boxes"].split(",")]


@pytest.mark.skipif(not shutil.which(CHROMIUM), reason="chromium is not installed")
def test_the_default_batchs_verdict_matrix_fits_1400px_and_scrolls_narrower(default_batch_report):
    index, tmp = default_batch_report
    html = index.read_text()
    assert html.count('<div class="matrix-scroll"><table class="verdict-matrix">') == 1
    scenes = len(list(bundled()))
    assert html.count("<th>", html.index('class="verdict-matrix"'), html.index("</thead>")) == scenes + 3
    dom = dump_dom(index.as_uri() + "?layout", tmp / "profile-1400", window=(1400, 1000))
    marker = status(dom)
    assert marker["status"] == "ok", marker
    viewport = int(marker["viewport-width"])
    assert viewport == 1400
    assert int(marker["page-width"]) <= viewport  # nothing makes the page scroll sideways
    right, visible, content, _ = _boxes(dom)[0]  # the verdict matrix's box comes first
    assert right <= viewport and content <= visible, (right, visible, content)  # fits: no scroll needed
    # A narrower window: the matrix scrolls inside its box, the page does not, the claim column stays.
    dom = dump_dom(index.as_uri() + "?layout", tmp / "profile-800", window=(800, 1000))
    marker = status(dom)
    assert int(marker["page-width"]) <= int(marker["viewport-width"]) == 800
    for right, visible, content, offset in _boxes(dom):
        assert right <= 800
        if content > visible:
            assert offset == 0  # scrolled to the far right, the first column is still at the left edge
    right, visible, content, offset = _boxes(dom)[0]
    assert content > visible  # the verdict matrix does scroll there
