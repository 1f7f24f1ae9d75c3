"""The command line's conventions (docs/usage.md "Command-line conventions"): --version, -q / -v on
stdlib logging, output on stdout and diagnostics on stderr, one set of exit codes, --json, plain
progress lines when stderr is not a terminal, and a named pip extra for each optional part."""

import json
import logging
import subprocess
import sys
from pathlib import Path

import pytest

from pipeline import cli, console

ROOT = Path(__file__).resolve().parents[1]


def visreuse(*argv, **kw):
    return subprocess.run(
        [sys.executable, "-m", "pipeline.cli", *argv], capture_output=True, text=True, cwd=ROOT, timeout=300, **kw
    )


def test_version_and_usage_errors():
    p = visreuse("--version")
    assert p.returncode == 0 and p.stdout.startswith("visreuse ")
    p = visreuse("render")  # a required argument missing: argparse's 2
    assert p.returncode == cli.USAGE == 2 and "required" in p.stderr and not p.stdout
    p = visreuse("plan", "no_such_scene")  # bad input: 2, the name on stderr, stdout empty
    assert p.returncode == 2 and "no_such_scene" in p.stderr and not p.stdout


def test_scenes_check_json_and_failure_exit(tmp_path):
    broken = tmp_path / "broken.usda"
    broken.write_text('#usda 1.0\n(\n  upAxis = "Q"\n)\n')
    p = visreuse("scenes", "check", "cornell", str(broken), "--json")
    rows = json.loads(p.stdout)  # stdout is the JSON alone
    assert [r["scene"] for r in rows] == ["cornell", str(broken)]
    assert rows[0]["ok"] and rows[0]["lights"] >= 1 and len(rows[0]["resolution"]) == 2
    assert not rows[1]["ok"] and rows[1]["error"]
    assert p.returncode == cli.FAILED == 1  # a check failed: 1


def test_quiet_and_verbose_set_the_logging_level():
    log = logging.getLogger("pipeline.batch.run")
    try:
        console.configure(-1)
        assert not log.isEnabledFor(logging.INFO) and log.isEnabledFor(logging.WARNING)
        assert console.progress(10, "render") is None  # -q: no progress either
        console.configure(1)
        assert log.isEnabledFor(logging.DEBUG)
        console.configure(0)
        assert log.isEnabledFor(logging.INFO) and not log.isEnabledFor(logging.DEBUG)
    finally:
        console.configure(0)
    p = visreuse("-q", "-v", "--version")
    assert p.returncode == 2 and "not allowed" in p.stderr


def test_progress_is_plain_lines_when_stderr_is_not_a_terminal(capsys, monkeypatch):
    console.configure(0)
    monkeypatch.setattr(console, "PLAIN_EVERY_S", 0.0)
    bar = console.progress(3, "render")
    assert isinstance(bar, console.PlainProgress)  # pytest's stderr is no terminal
    for name in ("a", "b", "c"):
        bar.set_postfix_str(name)
        bar.update()
    bar.close()
    lines = capsys.readouterr().err.splitlines()
    assert lines == [
        "visreuse: render: 1/3 job (a)",
        "visreuse: render: 2/3 job (b)",
        "visreuse: render: 3/3 job (c)",
    ]  # close() repeats nothing
    assert all("\r" not in line for line in lines)


def test_missing_optional_parts_name_their_extra(monkeypatch, tmp_path, capsys):
    from pipeline.commands.run import make_executor
    from renderers.mitsuba.plugin import MitsubaRenderer

    monkeypatch.setitem(sys.modules, "mitsuba", None)  # as if not installed
    ok, why = MitsubaRenderer().availability()
    assert not ok and why == "mitsuba not installed: pip install visreuse[mitsuba]"
    monkeypatch.setitem(sys.modules, "distributed", None)
    args = type("Args", (), {"executor": "dask", "scheduler": "tcp://127.0.0.1:1", "out": str(tmp_path)})()
    with pytest.raises(SystemExit) as e:
        make_executor(args, "run")
    assert e.value.code == 2 and "pip install visreuse[dask]" in capsys.readouterr().err
    # The preview renders in a subprocess: hide pyvista there the same way.
    jobs = tmp_path / "preview.json"
    jobs.write_text(json.dumps([{"scene": str(ROOT / "scenes/usd/cornell.usda"), "out": str(tmp_path / "p.png")}]))
    p = subprocess.run(
        [
            sys.executable,
            "-c",
            "import sys; sys.modules['pyvista'] = None; "
            "from reports.sections.preview_render import main; main(sys.argv[1])",
            str(jobs),
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
    )
    assert (
        p.returncode == 1
        and p.stderr.strip().splitlines()[-1] == "preview: pyvista not installed: pip install visreuse[preview]"
    )
