"""The generated report in real headless Chromium: scripts run without errors, every section
and image is there. Built from two real Embree batches (one with a failing method: trends)."""

import re
import shutil

import numpy as np
import OpenImageIO as oiio
import pytest
from chromium import CHROMIUM, dump_dom
from embree_wrapper import install
from test_batch import SPEC

from core.exr import read_exr
from pipeline.batch import spec as spec_mod
from pipeline.batch.run import run_batch
from pipeline.metrics.flip import flip_map
from pipeline.store import Store
from renderers.base import RenderResult
from reports.build import build_report
from reports.context import DEFAULT_PARAMS
from reports.images import magnitude_map
from reports.sections.preview import preview

DENOISE = "[denoise]\nenabled = true\n"  # each method job's last frame denoised and scored again


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("report")
    s = spec_mod.loads(SPEC + DENOISE)
    mp = pytest.MonkeyPatch()
    # First run: bitterli2020 fails (a wrapper in front of the real binary); second: all ok.
    install(tmp, mp, fail="bitterli2020")
    run_batch(s, tmp / "s.sqlite", tmp, progress=False)
    mp.undo()
    summary = run_batch(s, tmp / "s.sqlite", tmp, progress=False)
    return build_report(tmp / "s.sqlite", summary.run_id, tmp / "report"), tmp


@pytest.mark.skipif(not shutil.which(CHROMIUM), reason="chromium is not installed")
def test_report_in_headless_chromium(report):
    index, tmp = report
    dom = dump_dom(index.as_uri(), tmp / "profile")
    status = re.search(r'<div id="report-status"([^>]*)>', dom)
    assert status, "the report's script never wrote its status marker"
    attrs = dict(re.findall(r'data-([\w-]+)="([^"]*)"', status.group(1)))
    assert attrs["status"] == "ok" and attrs["errors"] == "0", dom[status.start() : status.start() + 500]
    assert attrs["broken-images"] == "0"
    assert int(attrs["images"]) > 0 and attrs["loaded-images"] == attrs["images"]  # every <img> decoded
    assert int(attrs["viewers"]) == 2  # one per scene x backend
    for section in ("overview", "scenes", "plots", "trends", "preview"):
        assert f'id="{section}"' in dom
    verdict_list = re.search(r'<ul class="verdicts">(.*?)</ul>', dom, re.S)  # the verdicts, each tested
    assert verdict_list and re.search(r'<li class="(ok|bad|unsure)"><b>cornell</b>', verdict_list.group(1))
    assert "bitterli2020" in verdict_list.group(1) and "seeds, p = " in verdict_list.group(1)
    imgs = re.findall(r'<img[^>]+src="([^"]+)"', dom)
    assert any("relerr" in i for i in imgs) and any(i.endswith(".svg") for i in imgs)
    assert any("trend_rmspe" in i for i in imgs)
    # Beside each method's relative-error map its FLIP map (2 scenes x 3 methods), with colour bars.
    flips = [i for i in imgs if i.endswith("_flip.png") and "colourbar" not in i]
    assert len(flips) == 6 and all(i.replace("_flip", "_relerr") in imgs for i in flips)
    assert "images/colourbar_flip.png" in imgs and "images/colourbar_relerr.png" in imgs
    # Trends as small multiples: one panel per scene.
    assert re.search(r'<img src="plots/trend_rmspe.svg"[^>]*data-panels="2"', dom)
    for src in imgs:  # offline: every asset is local
        assert not src.startswith("http") and (index.parent / src).is_file()
    assert "http://" not in index.read_text() and "https://" not in index.read_text()


def test_report_shows_the_scene_previews(report):
    index, _ = report
    html = index.read_text()
    for scene in ("cornell", "moving_occluder"):
        assert f"preview_{scene}.png" in html and (index.parent / "images" / f"preview_{scene}.png").is_file()
    assert "No preview" not in html


def last_frame(out: str) -> np.ndarray:
    return read_exr(RenderResult.load(out).frames[-1]).rgb


def test_flip_maps_are_the_per_pixel_flip_of_the_shown_frames(report):
    index, tmp = report
    with Store(tmp / "s.sqlite") as store:
        jobs = store.jobs(store.latest_run())
    j = jobs[(jobs.scene == "cornell") & (jobs.status == "ok")]
    ref = j[j.method == "reference"].iloc[0]
    restir = j[(j.method == "restir") & (j.params == DEFAULT_PARAMS)].sort_values("seed").iloc[0]
    values, _ = flip_map(last_frame(restir.out), last_frame(ref.out))
    expected = np.round(magnitude_map(values, 1.0) * 255)
    shown = oiio.ImageBuf(str(index.parent / "images" / "cornell_embree_restir_flip.png")).get_pixels(oiio.UINT8)
    assert shown.shape == expected.shape and values.max() > 0
    assert np.abs(shown.astype(float) - expected).max() <= 1  # rounding only


def test_accuracy_plots_carry_seed_interval_bars(report):
    index, _ = report
    html = index.read_text()
    assert "bars: 95 % t interval of the mean over 2 seeds" in html
    for scene in ("cornell", "moving_occluder"):
        for plot in ("ms_frame", "rays_per_pixel"):
            svg = (index.parent / "plots" / f"{scene}_embree_{plot}.svg").read_text()
            assert all(f'id="seed-ci-{m}"' in svg for m in ("restir", "bitterli2020", "wyman2021"))
    delay = (index.parent / "plots" / "moving_occluder_embree_delay.svg").read_text()
    assert 'id="seed-ci-restir"' in delay


def test_preview_failure_is_explained(tmp_path):
    # A scene whose file is gone: the preview section says why instead of failing.
    assert "not found" in preview(str(tmp_path / "gone.usda"), tmp_path / "p.png")


@pytest.mark.skipif(not shutil.which(CHROMIUM), reason="chromium is not installed")
def test_overview_matrix_pass_bars_and_the_sortable_table(report):
    index, tmp = report
    html = index.read_text()
    # A scene x method matrix per metric, one winner per scene row, intervals on hover.
    matrices = re.findall(r'<table class="win-matrix" data-metric="([\w.]+)">(.*?)</table>', html, re.S)
    assert {"rmspe", "ms_frame"} <= {m for m, _ in matrices}
    for _, body in matrices:
        rows = re.findall(r"<tr><th>[^<]+</th>(.*?)</tr>", body.split("<tbody>", 1)[1], re.S)
        assert rows
        for row in rows:
            assert row.count(" winner") == row.count("★") >= 1  # several only on an exact tie
    assert "95 % interval" in html
    # Per-pass stacked bars: the segments of a bar add up to its share of the longest bar.
    bars = re.findall(r'<div class="stack">(.*?)</div>', html, re.S)
    assert bars
    widths = [sum(float(w) for w in re.findall(r"width: ([\d.]+)%", b)) for b in bars]
    assert max(widths) == pytest.approx(100, abs=0.01) and all(0 < w <= 100.01 for w in widths)
    # Sorting and filtering, run by the report's own script in Chromium (preset from the URL).
    dom = dump_dom(index.as_uri() + "?sort=RMSPE&dir=desc", tmp / "profile-sort")
    table = re.search(r'<table class="metrics sortable" id="metrics-table"([^>]*)>(.*?)</table>', dom, re.S)
    assert 'data-sorted="RMSPE desc"' in table.group(1)
    rmspe_col = 4
    values = [
        float(v)
        for v in re.findall(
            r"<tr>" + r"(?:<td[^>]*>[^<]*</td>\s*)" * rmspe_col + r'<td class="num" data-value="([^"]+)"',
            table.group(2),
        )
    ]
    assert len(values) >= 2 and values == sorted(values, reverse=True)
    dom = dump_dom(index.as_uri() + "?filter=bitterli2020", tmp / "profile-filter")
    table = re.search(r'<table class="metrics sortable" id="metrics-table"([^>]*)>', dom)
    shown = int(re.search(r'data-shown="(\d+)"', table.group(1)).group(1))
    assert 0 < shown < html.count("<tr><td>cornell</td>")
    status = re.search(r'<div id="report-status"([^>]*)>', dom).group(1)
    assert 'data-errors="0"' in status


@pytest.mark.skipif(not shutil.which(CHROMIUM), reason="chromium is not installed")
def test_denoised_matrices_table_gallery_and_verdicts(report):
    """The "after denoising" parts: win matrices, the table's column set, each method's denoised
    image beside its raw one in the scene's viewer, and the verdict rows after denoising."""
    index, tmp = report
    dom = dump_dom(index.as_uri() + "?sort=RMSPE%20after%20denoising&dir=asc", tmp / "profile-denoised")
    status = re.search(r'<div id="report-status"([^>]*)>', dom).group(1)
    assert 'data-errors="0"' in status and 'data-broken-images="0"' in status
    matrices = dict(re.findall(r'<table class="win-matrix" data-metric="([\w.]+)">(.*?)</table>', dom, re.S))
    assert {"denoised.rmspe", "denoised.flip"} <= set(matrices)
    assert matrices["denoised.rmspe"].count("★") >= 2  # a winner per scene row
    table = re.search(r'<table class="metrics sortable" id="metrics-table"([^>]*)>(.*?)</table>', dom, re.S)
    assert 'data-sorted="RMSPE after denoising asc"' in table.group(1)
    heads = re.findall(r"<th[^>]*>([^<]+)</th>", table.group(2).split("</thead>")[0])
    assert heads[-4:] == [f"{m} after denoising" for m in ("RMSPE", "mean error", "FLIP", "colour leak")]
    col = heads.index("RMSPE after denoising")
    cells = r"<tr>" + r"(?:<td[^>]*>[^<]*</td>\s*)" * col + r'<td class="num after-denoising" data-value="([^"]*)"'
    values = [float(v) for v in re.findall(cells, table.group(2)) if v]
    assert len(values) >= 6 and values == sorted(values)
    # The gallery: every method's denoised image beside its raw one, in the scene's one viewer.
    for scene in ("cornell", "moving_occluder"):
        for method in ("restir", "bitterli2020", "wyman2021"):
            raw = f"images/{scene}_embree_{method}_+0.png"
            after = f"images/{scene}_embree_{method}_denoised_+0.png"
            assert raw in dom and after in dom and (index.parent / after).is_file()
            assert dom.index(raw) < dom.index(after)
    viewers = re.findall(r"data-images='([^']+)'", index.read_text())
    assert len(viewers) == 2 and all("restir after denoising" in v for v in viewers)
    verdict_list = re.search(r'<ul class="verdicts">(.*?)</ul>', dom, re.S).group(1)
    assert re.search(r"bitterli2020 (darkens|does NOT darken \(it brightens\)), after denoising", verdict_list) or (
        "cannot tell whether bitterli2020 darkens, after denoising" in verdict_list
    )
    matrix = re.search(r'<table class="verdict-matrix">(.*?)</table>', dom, re.S).group(1)
    assert "<td>bitterli2020 darkens, after denoising</td>" in matrix
