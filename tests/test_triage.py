"""A nightly regression triaged on one page (issue 31). Two real nightly runs of a tiny spec on
Embree and `scaled`, a test plugin installed through the plugin registry (tests/scaled_backend.py)
whose frames come out 3% brighter on the second night, each night at its own commit of a small
git repository: the second night's report has a triage card per regressed (scene, backend,
method) with both nights' frames, their difference map, the cross-backend message and both
revisions with the commits between; Chromium opens it; the JUnit failure names the card;
`visreuse compare` draws the same cards for any two runs."""

import contextlib
import html as html_mod
import io
import json
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET

import OpenImageIO as oiio
import pytest
from chromium import CHROMIUM, dump_dom, status
from command_line import run_command
from scaled_backend import FACTOR, register

from core import provenance
from pipeline.batch import junit, triage
from pipeline.batch.nightly import Regression
from pipeline.store import Store
from pipeline.store.migrations import MIGRATIONS, migrate
from reports.sections import triage as triage_section

SPEC = """
scenes = ["cornell"]
backends = ["embree", "scaled"]
methods = ["restir"]
seeds = [0, 1, 2]
frames = 2
resolution = [24, 16]
[reference]
spp = 16
"""
SUBJECT = "Brighten the scaled backend by 3%"


def _git_repo(folder) -> tuple[str, str]:
    """A repository with two commits: (the first's hash, the second's)."""
    folder.mkdir()
    git = ["git", "-C", str(folder), "-c", "user.name=t", "-c", "user.email=t@t", "-c", "commit.gpgsign=false"]
    subprocess.run([*git, "init", "-q"], check=True)
    revs = []
    for subject in ("The last good night", SUBJECT):
        subprocess.run([*git, "commit", "-q", "--allow-empty", "-m", subject], check=True)
        revs.append(subprocess.run([*git, "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip())
    return revs[0], revs[1]


def _command(*argv) -> tuple[int, str]:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        rc = run_command(*map(str, argv))
    return rc, out.getvalue()


@pytest.fixture(scope="module")
def nights(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("triage")
    mp = pytest.MonkeyPatch()
    register(tmp / "plugins", mp)
    good, bad = _git_repo(tmp / "repo")
    mp.setattr(triage_section, "GIT_ROOT", tmp / "repo")
    (tmp / "spec.toml").write_text(SPEC)
    # No timing rule: 24x16 frames take a millisecond, and a busy machine makes that five.
    (tmp / "thresholds.toml").write_text("ms_frame_min_ms = 1e9\n")
    nightly = ("nightly", tmp / "spec.toml", "--store", tmp / "s.sqlite", "--out", tmp, "--no-progress")
    nightly += ("--thresholds", tmp / "thresholds.toml")
    mp.setattr(provenance, "git_revision", lambda: good)
    first, _ = _command(*nightly)
    mp.setattr(provenance, "git_revision", lambda: bad)
    mp.setenv(FACTOR, "1.03")
    second, out = _command(*nightly, "--junit", tmp / "junit.xml", "--json")
    yield {"tmp": tmp, "rc": (first, second), "summary": json.loads(out), "revisions": (good, bad)}
    mp.undo()


def _card(html: str, anchor: str) -> str:
    found = re.search(rf'<article class="triage-card[^"]*" id="{anchor}">(.*?)</article>', html, re.S)
    assert found, f"no card {anchor}"
    return found.group(1)


def test_the_planted_regression_has_a_card_with_both_frames_their_difference_and_the_commits(nights):
    tmp, (good, bad) = nights["tmp"], nights["revisions"]
    assert nights["rc"] == (0, 1)  # the first night has no baseline; the second regressed
    summary = nights["summary"]
    assert summary["baseline_run_id"] == 1
    kinds = {(r["kind"], r["card"].rsplit("#", 1)[1]) for r in summary["regressions"]}
    assert kinds == {
        ("cross_backend", "triage-cornell-scaled-restir"),
        ("cross_backend", "triage-cornell-scaled-reference"),
    }
    with Store(tmp / "s.sqlite") as st:
        found = st.regressions(2)
        plan = st.scenes(2).plan_text.iloc[0]
    restir = found[found.method == "restir"].iloc[0]
    assert restir.threshold == 0.01 and abs(restir.before) < 1e-6 and 0.025 < restir.after < 0.035
    assert "p = nan" not in " ".join(found.message) and "p = " in restir.message
    assert plan.splitlines()[0].endswith("this run renders 2 frame(s) at 24x16")  # the run's, not the scene's
    index = tmp / "reports" / "run-2" / "index.html"
    html = index.read_text()
    assert html.index('id="triage"') < html.index('id="overview"')  # the first thing the page shows
    card = _card(html, "triage-cornell-scaled-restir")
    frames = re.findall(r'<img class="triage-frame" src="([^"]+)"', card)
    assert len(frames) == 2 and "run 1 (baseline)" in card and "run 2 (this run)" in card
    (diff,) = re.findall(r'<img class="triage-diff" src="([^"]+)"', card)
    (bar,) = re.findall(r'<img class="colour-bar" src="([^"]+)"', card)
    assert "differs from embree" in card and "beyond ±1.0%" in card
    assert re.search(r"xref.rel_mean_error</td><td class=\"num\">[+-]0\.00% → \+(2\.9|3\.0)\d%", card)
    assert "|difference| &gt; 1.0%, significantly" in card
    assert "moved by +3.00% on scaled and by +0.00% on embree, the cross-reference" in card  # the suspect
    assert (
        f'<code class="rev-before">{good[:12]}</code>' in card and f'<code class="rev-after">{bad[:12]}</code>' in card
    )
    assert f"{good[:12]}..{bad[:12]}" in card and SUBJECT in card
    assert "seeds</th><td>1 of 3 regressed (0)" in card  # one card for the group of 3 seeds
    for src in (*frames, diff, bar):
        assert (index.parent / src).is_file()
    # The difference map: 3% brighter everywhere, on a scale that saturates at ±5%.
    shown = oiio.ImageBuf(str(index.parent / diff)).get_pixels(oiio.UINT8).astype(float)
    assert "saturating at ±5%" in card and shown[..., 0].mean() > shown[..., 2].mean() + 40  # red: brighter
    before, after = (oiio.ImageBuf(str(index.parent / f)).get_pixels(oiio.FLOAT) for f in frames)
    assert after.mean() > before.mean()  # one exposure for both: tonight's frame shows brighter
    viewer = re.search(r"<div class=\"viewer\" data-wipe=\"run 1 \| run 2\" data-images='([^']+)'>", card)
    assert [v["label"] for v in json.loads(html_mod.unescape(viewer.group(1)))] == [
        "run 1 (baseline)",
        "run 2 (this run)",
    ]


@pytest.mark.skipif(not shutil.which(CHROMIUM), reason="chromium is not installed")
def test_the_triage_card_in_headless_chromium(nights):
    tmp = nights["tmp"]
    index = tmp / "reports" / "run-2" / "index.html"
    dom = dump_dom(index.as_uri() + "#triage-cornell-scaled-restir", tmp / "profile")
    marker = status(dom)
    assert marker["status"] == "ok" and marker["errors"] == "0", marker
    assert marker["broken-images"] == "0" and marker["loaded-images"] == marker["images"]
    assert int(marker["viewers"]) == 2 + 2  # the scenes' (cornell x 2 backends) and one a card
    card = _card(dom, "triage-cornell-scaled-restir")
    assert 'class="exposure"' in card and "left: run 1 (baseline), right: run 2 (this run)" in card


def test_the_junit_failure_names_its_card(nights):
    tmp = nights["tmp"]
    suite = ET.parse(tmp / "junit.xml").getroot()[0]
    case = next(
        c
        for c in suite.iter("testcase")
        if (c.get("classname"), c.get("name")) == ("visreuse.cornell.scaled", "restir")
    )
    (failure,) = case.findall("failure")
    assert failure.get("type") == "cross_backend"
    assert failure.text.endswith(
        f"triage card: {tmp / 'reports' / 'run-2' / 'index.html'}#triage-cornell-scaled-restir"
    )


def test_compare_draws_the_cards_for_any_two_runs(nights):
    tmp = nights["tmp"]
    store = ("--store", tmp / "s.sqlite", "--thresholds", tmp / "thresholds.toml")  # the nights' thresholds
    rc, out = _command("compare", 1, 2, *store, "--json")
    assert rc == 1
    result = json.loads(out)
    assert result["same_spec"] and {r["kind"] for r in result["regressions"]} == {"cross_backend"}
    page = tmp / "reports" / "compare-1-2" / "index.html"
    assert result["page"] == str(page) and result["regressions"][0]["card"].startswith(f"{page}#triage-cornell-scaled-")
    html = page.read_text()
    assert 'id="triage-cornell-scaled-restir"' in html and '<a href="../run-2/index.html">its report</a>' in html
    assert all((page.parent / src).is_file() for src in re.findall(r'<img[^>]+src="([^"]+)"', html))
    rc, out = _command("compare", 1, 1, *store, "--out", tmp / "same")
    assert rc == 0 and out.strip() == str(tmp / "same" / "index.html")
    assert "No regression of run 1 against run 1" in (tmp / "same" / "index.html").read_text()
    assert _command("compare", 1, 9, *store)[0] == 2  # no such run: bad input


def test_cards_group_seeds_and_follow_severity():
    def r(kind, method, seed, before=None, after=None):
        return Regression(kind, f"{kind} {method} {seed}", "k", "a", "embree", method, "{}", seed, kind, before, after)

    found = [
        r("ms_frame", "restir", 0, 10.0, 20.0),
        r("rmspe", "restir", 1, 0.4, 0.5),
        r("rmspe", "restir", 0, 0.4, 0.8),
        r("rmspe", "wyman2021", 2, 0.4, 0.45),
        r("job_failed", "tokuyoshi2024+bitterli2020", 3),
        Regression("nan", "run-level", None, None, None, None, None, None, "flip"),
    ]
    cards = triage.groups(found)
    assert [c.anchor for c in cards] == [
        "triage-a-embree-tokuyoshi2024_bitterli2020",  # a failed job first
        "triage-a-embree-restir",  # RMSPE +100% before +12%
        "triage-a-embree-wyman2021",
        triage.RUN_ANCHOR,  # what belongs to no combination, last
    ]
    restir = cards[1]
    assert restir.seeds == [0, 1] and restir.kinds == ["rmspe", "ms_frame"]
    assert [(x.kind, x.seed) for x in restir.regressions] == [("rmspe", 0), ("rmspe", 1), ("ms_frame", 0)]


def test_a_store_whose_schema_is_not_ours_fails_the_night_before_anything_renders(tmp_path, capsys):
    import sqlite3

    (tmp_path / "spec.toml").write_text(SPEC.replace('"embree", "scaled"', '"embree"'))
    conn = sqlite3.connect(tmp_path / "new.sqlite")
    migrate(conn, MIGRATIONS + ["SELECT 1;"])  # a newer visreuse's store
    conn.close()
    conn = sqlite3.connect(tmp_path / "hand.sqlite")
    migrate(conn)
    conn.execute("ALTER TABLE regressions DROP COLUMN threshold")  # edited by hand
    conn.close()
    for store, words in (("new.sqlite", "newer than this visreuse knows"), ("hand.sqlite", "regressions.threshold")):
        argv = (
            "nightly",
            tmp_path / "spec.toml",
            "--store",
            tmp_path / store,
            "--out",
            tmp_path / "out",
            "--no-progress",
        )
        assert run_command(*map(str, argv)) == 1
        err = capsys.readouterr().err
        assert f"store {tmp_path / store}: SchemaError" in err and words in err
        assert not (tmp_path / "out" / "jobs").exists() or not any((tmp_path / "out" / "jobs").iterdir())


def test_junit_without_a_report_names_no_card(tmp_path):
    with Store(tmp_path / "s.sqlite") as st:
        run = st.start_run({}, {}, {})
        st.record_job(run, "k", scene="a", backend="embree", method="restir", params={}, seed=0, frames=1, status="ok")
        found = [Regression("rmspe", "a/embree/restir seed 0: rmspe up", "k", "a", "embree", "restir", "{}", 0)]
        plain = junit.build(st, run, None, found).getroot().find(".//failure").text
        linked = junit.build(st, run, None, found, "r/index.html").getroot().find(".//failure").text
    assert "triage card" not in plain and linked == plain + "\ntriage card: r/index.html#triage-a-embree-restir"
