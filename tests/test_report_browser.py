"""The generated report in real headless Chromium: scripts run without errors, every section
and image is there. Built from two real Embree batches (one with a failing method: trends)."""
import re
import shutil
import subprocess

import pytest

from pipeline.batch import spec as spec_mod
from pipeline.batch.run import run_batch
from reports.build import build_report
from reports.sections.preview import preview
from test_batch import SPEC

from embree_wrapper import install

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"


def dump_dom(url: str, profile) -> str:
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           f"--user-data-dir={profile}", "--virtual-time-budget=5000", "--dump-dom", url]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=90)
    assert r.returncode == 0, r.stderr[-2000:]
    return r.stdout


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("report")
    s = spec_mod.loads(SPEC)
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
    assert attrs["status"] == "ok" and attrs["errors"] == "0", dom[status.start():status.start() + 500]
    assert attrs["broken-images"] == "0"
    assert int(attrs["viewers"]) == 2                       # one per scene x backend
    for section in ("overview", "scenes", "plots", "trends", "preview"):
        assert f'id="{section}"' in dom
    verdict_list = re.search(r'<ul class="verdicts">(.*?)</ul>', dom, re.S)   # the verdicts, each tested
    assert verdict_list and re.search(r'<li class="(ok|bad|unsure)"><b>cornell</b>', verdict_list.group(1))
    assert "bitterli2020" in verdict_list.group(1) and "seeds, p = " in verdict_list.group(1)
    imgs = re.findall(r'<img[^>]+src="([^"]+)"', dom)
    assert any("relerr" in i for i in imgs) and any(i.endswith(".svg") for i in imgs)
    assert any("trend_rmspe" in i for i in imgs)
    for src in imgs:                                        # offline: every asset is local
        assert not src.startswith("http") and (index.parent / src).is_file()
    assert "http://" not in index.read_text() and "https://" not in index.read_text()


def test_report_shows_the_scene_previews(report):
    index, _ = report
    html = index.read_text()
    assert "preview_cornell.png" in html and (index.parent / "images" / "preview_cornell.png").is_file()


def test_preview_failure_is_explained(tmp_path):
    # A scene whose file is gone: the preview section says why instead of failing.
    assert "not found" in preview(str(tmp_path / "gone.usda"), tmp_path / "p.png")
