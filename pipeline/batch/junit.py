"""A nightly run as JUnit XML, the format CI dashboards (Jenkins, GitLab, GitHub) show natively.

One <testcase> per (scene, backend, method) of the run: classname `visreuse.SCENE.BACKEND`, name
METHOD, time the summed render seconds of its jobs. Each regression of that combination is one
<failure type=KIND> (Jenkins' schema allows several per case); a failed job that is not already
a job_failed regression (no baseline, or failed both nights) is a failure too; a combination
whose every job was skipped is <skipped>. Regressions and run problems that belong to no
combination go to one more case, `visreuse.run` / `problems`. Given the report's path, each
regression's failure text ends with its triage card there (`REPORT#triage-SCENE-BACKEND-METHOD`,
triage.anchor): the dashboard's failure leads to tonight's and the last good night's images.
"""

from __future__ import annotations

import platform
import xml.etree.ElementTree as ET
from collections import defaultdict
from pathlib import Path

from . import triage
from .nightly import Regression


def _case(suite: ET.Element, classname: str, name: str, seconds: float) -> ET.Element:
    return ET.SubElement(suite, "testcase", classname=classname, name=name, time=f"{seconds:.3f}")


def _fail(case: ET.Element, kind: str, message: str, detail: str = "") -> None:
    ET.SubElement(case, "failure", type=kind, message=message).text = detail or message


def _card(report: str | Path | None, r: Regression) -> str:
    return f"\ntriage card: {report}#{triage.anchor(r.scene, r.backend, r.method)}" if report else ""


def build(
    store, run_id: int, baseline: int | None, regressions: list[Regression], report: str | Path | None = None
) -> ET.ElementTree:
    """report: the run's report (index.html), whose triage cards the failures name."""
    jobs = store.jobs(run_id)
    timings = store.timings(run_id)
    if not timings.empty and (timings["pass"] == "total").any():
        timings = timings[timings["pass"] == "total"]  # passes add up to it: count once
    seconds = timings.groupby("job_key")["ms"].sum() / 1000.0 if not timings.empty else {}
    by_combo = defaultdict(list)
    for r in regressions:
        by_combo[(r.scene, r.backend, r.method)].append(r)
    run = store.run(run_id)
    suite = ET.Element(
        "testsuite",
        name=f"visreuse nightly run {run_id}",
        timestamp=str(run["started"]),
        hostname=str(run.get("host") or platform.node()),
    )
    props = ET.SubElement(suite, "properties")
    for key, value in (
        ("run_id", run_id),
        ("baseline_run_id", baseline if baseline else "none"),
        ("git_revision", run.get("git_revision") or "unknown"),
    ):
        ET.SubElement(props, "property", name=key, value=str(value))
    for (scene, backend, method), group in jobs.groupby(["scene", "backend", "method"], sort=True):
        case = _case(
            suite,
            f"visreuse.{scene}.{backend}",
            method,
            sum(float(seconds.get(k, 0.0)) for k in group.key) if len(seconds) else 0.0,
        )
        found = by_combo.pop((scene, backend, method), [])
        for r in found:
            detail = f"seed {r.seed}, params {r.params}: {r.message}" if r.seed is not None else r.message
            _fail(case, r.kind, r.message, detail + _card(report, r))
        regressed = {(r.seed, r.params) for r in found if r.kind == "job_failed"}
        for job in group.itertuples():
            if job.status == "failed" and (job.seed, job.params) not in regressed:
                _fail(case, "job_failed", f"seed {job.seed} failed: {job.reason}", f"params {job.params}: {job.reason}")
        if not found and (group.status == "skipped").all():
            ET.SubElement(case, "skipped", message=str(group.reason.iloc[0] or "skipped"))
    leftovers = [r for rs in by_combo.values() for r in rs]
    problems = store.problems(run_id)
    if leftovers or problems:
        case = _case(suite, "visreuse.run", "problems", 0.0)
        for r in leftovers:
            _fail(case, r.kind, r.message, r.message + _card(report, r))
        for text in problems:
            _fail(case, "problem", text)
    cases = suite.findall("testcase")
    tests = str(len(cases))
    failures = str(sum(len(c.findall("failure")) for c in cases))
    seconds = f"{sum(float(c.get('time') or 0.0) for c in cases):.3f}"
    suite.set("tests", tests)
    suite.set("failures", failures)
    suite.set("errors", "0")
    suite.set("skipped", str(sum(len(c.findall("skipped")) for c in cases)))
    suite.set("time", seconds)
    root = ET.Element("testsuites", name="visreuse nightly", tests=tests, failures=failures, errors="0", time=seconds)
    root.append(suite)
    ET.indent(root)
    return ET.ElementTree(root)


def write(
    path: str | Path,
    store,
    run_id: int,
    baseline: int | None,
    regressions: list[Regression],
    report: str | Path | None = None,
) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    build(store, run_id, baseline, regressions, report).write(path, encoding="utf-8", xml_declaration=True)
    return path
