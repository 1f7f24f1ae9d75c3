"""`visreuse nightly`: a batch compared with the last finished run of the same spec; each
regression is named, stored and shown in the report's trends; any exits non-zero. The
regressions are real: a wrapper process in front of the Embree binary makes one method fail
and another come out brighter (tests/embree_wrapper.py)."""

import json
import re
import xml.etree.ElementTree as ET

import pytest
from command_line import run_command
from embree_wrapper import install
from tiny_specs import tiny_cornell

from pipeline.batch import nightly
from pipeline.store import Store

TINY = tiny_cornell(seeds=(0,))


def _nightly(tmp_path, *extra):
    return run_command(
        "nightly", tmp_path / "spec.toml", "--store", tmp_path / "s.sqlite", "--out", tmp_path, "--no-progress", *extra
    )


def test_unchanged_night_passes_and_a_broken_one_names_its_regressions(tmp_path, monkeypatch, capsys):
    (tmp_path / "spec.toml").write_text(TINY)
    assert _nightly(tmp_path) == 0  # first night: no baseline
    assert "baseline: none" in capsys.readouterr().err
    assert _nightly(tmp_path, "--json") == 0  # the same again: nothing moved
    out, err = capsys.readouterr()
    assert "baseline: run 1" in err
    summary = json.loads(out)  # --json: stdout is one JSON object
    assert summary["run_id"] == 2 and summary["baseline_run_id"] == 1 and summary["regressions"] == []
    assert summary["counts"]["failed"] == 0 and summary["report"].endswith("run-2/index.html")
    install(tmp_path, monkeypatch, fail="bitterli2020", scale="restir", factor=1.6)
    assert _nightly(tmp_path, "--fresh", "--junit", tmp_path / "junit.xml") == 1  # --fresh: the wrapper renders
    err = capsys.readouterr().err
    assert "REGRESSION job_failed: cornell/embree/bitterli2020 seed 0: was ok in run 2, now failed" in err
    assert "REGRESSION rmspe: cornell/embree/restir seed 0" in err
    with Store(tmp_path / "s.sqlite") as st:
        assert st.regressions(1).empty and st.regressions(2).empty
        found = st.regressions(3)
        assert set(found.baseline_run_id) == {2}
        assert {"job_failed", "rmspe"} <= set(found.kind)
        rm = found[found.kind == "rmspe"].iloc[0]
        assert rm.method == "restir" and rm.after > rm.before * 1.1
    report = (tmp_path / "reports" / "run-3" / "index.html").read_text()
    assert "Regressions against run 2" in report and "was ok in run 2, now failed" in report
    # Triage (issue 31): the failed job's card first, the baseline's frame beside tonight's reason.
    cards = re.findall(r'<article class="triage-card sev-(\w+)" id="([^"]+)">', report)
    assert cards[0] == ("job_failed", "triage-cornell-embree-bitterli2020")
    assert cards[1] == ("rmspe", "triage-cornell-embree-restir")  # then only time: a --fresh night's ms/frame may move
    assert {kind for kind, _ in cards[2:]} <= {"ms_frame"}
    assert "injected failure for bitterli2020" in report
    # Trends link each run to its predecessor, and the links lead to real reports.
    links = dict(
        re.findall(
            r'<a class="run-link" href="([^"]+)">run \d+</a></td><td>[^<]*</td><td>[^<]*</td>'
            r'<td>(?:<a class="previous-link" href="([^"]+)")?',
            report,
        )
    )
    assert links == {
        "../run-3/index.html": "../run-2/index.html",
        "../run-2/index.html": "../run-1/index.html",
        "../run-1/index.html": "",
    }
    for target in links:
        assert (tmp_path / "reports" / "run-3" / target).resolve().is_file()
    failures = ET.parse(tmp_path / "junit.xml").getroot().iter("failure")
    assert {"job_failed", "rmspe"} <= {f.get("type") for f in failures}


def _store_with(tmp_path, runs: list[list[dict]], spec=None):
    """Runs of one spec in a store, each a list of jobs {method, status, metrics}."""
    st = Store(tmp_path / "s.sqlite")
    for jobs in runs:
        run = st.start_run(spec or {"scenes": ["a"], "_source": "x.toml"}, {}, {})
        for i, j in enumerate(jobs):
            st.record_job(
                run,
                f"k{i}-{run}",
                scene="a",
                backend=j.get("backend", "embree"),
                method=j["method"],
                params={},
                seed=0,
                frames=2,
                status=j.get("status", "ok"),
                reason=j.get("reason", ""),
            )
            st.record_metrics(run, f"k{i}-{run}", j.get("metrics", {}))
        st.finish_run(run)
    return st


def test_nan_and_timing_rules(tmp_path):
    st = _store_with(
        tmp_path,
        [
            [{"method": "restir", "metrics": {"rmspe": 0.5, "flip": 0.1, "ms_frame": 10.0}}],
            [{"method": "restir", "metrics": {"rmspe": 0.54, "flip": float("nan"), "ms_frame": 14.0}}],
        ],
    )
    with st:
        assert nightly.baseline_run(st, 2) == 1 and nightly.baseline_run(st, 1) is None
        found = nightly.compare(st, 2, 1, nightly.Thresholds())
        kinds = {(r.kind, r.metric) for r in found}
        # rmspe +8 % is under 10 %; ms_frame +40 % is over 25 % and over 1 ms; flip went NaN
        assert kinds == {("nan", "flip"), ("ms_frame", "ms_frame")}
        loose = tmp_path / "t.toml"
        loose.write_text("ms_frame_rel = 0.5\nxref_margin = 0.05\n")
        assert {r.kind for r in nightly.compare(st, 2, 1, nightly.Thresholds.load(loose))} == {"nan"}
        bad = tmp_path / "bad.toml"
        bad.write_text("rmspe = 0.1\n")
        with pytest.raises(ValueError, match="unknown thresholds"):
            nightly.Thresholds.load(bad)


TWO_BACKENDS = """
scenes = ["colour_leak"]
backends = ["embree", "vulkan"]
methods = ["restir"]
seeds = [0, 1, 2, 3]
frames = 2
resolution = [48, 27]
[reference]
spp = 64
"""


def test_a_two_percent_bias_in_one_backend_is_a_cross_backend_regression(tmp_path, monkeypatch):
    """The backends share the random numbers, so seed by seed their whole-image means differ
    only by their disagreement: its spread over 4 seeds is what the 1% margin is tested
    against. Embree's restir made 2% brighter by the wrapper (a real process in front of the
    binary) is flagged, on vulkan's restir, and nothing is flagged without it; the former rule
    (xref.rmspe above its own RMSPE by 0.25) sees nothing here."""
    from pipeline.batch import spec as spec_mod
    from pipeline.batch.run import run_batch

    spec = spec_mod.loads(TWO_BACKENDS, "two.toml")
    clean = run_batch(spec, tmp_path / "s.sqlite", tmp_path / "clean", progress=False)
    install(tmp_path, monkeypatch, scale="restir", factor=1.02)
    biased = run_batch(spec, tmp_path / "s.sqlite", tmp_path / "biased", progress=False)
    with Store(tmp_path / "s.sqlite") as st:
        assert not [
            r for r in nightly.compare(st, clean.run_id, None, nightly.Thresholds()) if r.kind == "cross_backend"
        ]
        found = [r for r in nightly.compare(st, biased.run_id, None, nightly.Thresholds()) if r.kind == "cross_backend"]
        assert [(r.backend, r.method) for r in found] == [("vulkan", "restir")], found
        assert -0.025 < found[0].after < -0.015 and "beyond ±1.0%" in found[0].message
        wide = nightly._jobs_with_metrics(st, biased.run_id)
        old_rule = wide[(wide.backend == "vulkan") & (wide.method == "restir")]
        assert (old_rule["xref.rmspe"] - old_rule["rmspe"] < 0.25).all()


def test_baseline_is_the_same_spec_only(tmp_path):
    st = _store_with(tmp_path, [[{"method": "restir"}]], spec={"scenes": ["a"], "_source": "one.toml"})
    with st:
        other = st.start_run({"scenes": ["b"], "_source": "one.toml"}, {}, {})
        st.finish_run(other)
        same_elsewhere = st.start_run({"scenes": ["a"], "_source": "/other/path.toml"}, {}, {})
        st.finish_run(same_elsewhere)
        assert nightly.baseline_run(st, other) is None
        assert nightly.baseline_run(st, same_elsewhere) == 1  # same content, other file: same spec


def test_junit_has_a_case_per_combination_and_a_failure_per_regression(tmp_path):
    from pipeline.batch import junit

    st = _store_with(
        tmp_path,
        [
            [
                {"method": "restir", "metrics": {"rmspe": 0.5}},
                {"method": "wyman2021", "metrics": {"rmspe": 0.4}},
                {"method": "bitterli2020", "metrics": {"rmspe": 0.3}},
                {"method": "reference", "backend": "vulkan", "status": "skipped", "reason": "no Vulkan device"},
            ],
            [
                {"method": "restir", "metrics": {"rmspe": 0.9}},  # rmspe up 80 %
                {"method": "wyman2021", "status": "failed", "reason": "binary crashed"},
                {"method": "bitterli2020", "metrics": {"rmspe": 0.3}},
                {"method": "reference", "backend": "vulkan", "status": "skipped", "reason": "no Vulkan device"},
            ],
        ],
    )
    baseline, found = nightly.check(st, 2, nightly.Thresholds())
    path = junit.write(tmp_path / "junit" / "nightly.xml", st, 2, baseline, found)
    st.close()
    root = ET.parse(path).getroot()
    # The shape Jenkins' / GitLab's JUnit readers expect: testsuites > testsuite > testcase.
    assert root.tag == "testsuites" and [c.tag for c in root] == ["testsuite"]
    suite = root[0]
    assert [c.tag for c in suite] == ["properties"] + ["testcase"] * 4  # skipped both nights: no regression
    cases = {(c.get("classname"), c.get("name")): c for c in suite.findall("testcase")}
    assert set(cases) == {
        ("visreuse.a.embree", "restir"),
        ("visreuse.a.embree", "wyman2021"),
        ("visreuse.a.embree", "bitterli2020"),
        ("visreuse.a.vulkan", "reference"),
    }
    for c in cases.values():
        float(c.get("time"))
        for f in c.findall("failure"):
            assert f.get("type") and f.get("message") and f.text
    rmspe = cases[("visreuse.a.embree", "restir")].findall("failure")
    assert [f.get("type") for f in rmspe] == ["rmspe"] and "restir" in rmspe[0].get("message")
    failed = cases[("visreuse.a.embree", "wyman2021")].findall("failure")
    assert {f.get("type") for f in failed} == {"job_failed"}
    assert not cases[("visreuse.a.embree", "bitterli2020")].findall("failure")
    assert cases[("visreuse.a.vulkan", "reference")].find("skipped").get("message") == "no Vulkan device"
    n_failures = sum(len(c.findall("failure")) for c in cases.values())
    assert n_failures == len([r for r in found if r.scene]) >= 2
    assert suite.get("tests") == root.get("tests") == "4"
    assert suite.get("failures") == root.get("failures") == str(n_failures)
    assert suite.get("skipped") == "1" and suite.get("errors") == "0"
    props = {p.get("name"): p.get("value") for p in suite.find("properties")}
    assert props["run_id"] == "2" and props["baseline_run_id"] == "1"
