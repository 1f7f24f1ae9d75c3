"""The shipped nightly schedule (deploy/): systemd's own checker accepts the service and timer
(any warning counts as a failure: systemd ignores unknown keys with only a warning), the timer
starts the shipped service, and the service and the cron line run the same `visreuse nightly`
in the container with the store on a volume and JUnit written."""

import configparser
import re
import shlex
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DEPLOY = ROOT / "deploy"
SERVICE = DEPLOY / "visreuse-nightly.service"
TIMER = DEPLOY / "visreuse-nightly.timer"
ANALYZE = shutil.which("systemd-analyze")


def unit(path: Path) -> configparser.ConfigParser:
    parser = configparser.ConfigParser(strict=False, interpolation=None)
    parser.optionxform = str
    parser.read_string(path.read_text().replace("\\\n", " "))
    return parser


def nightly_argv(command: str) -> list[str]:
    words = shlex.split(command)
    return words[words.index("nightly") - 1 :]


# scripts/setup.sh installs systemd (and podman, which ExecStart names); only a system without
# Debian's packages cannot have the checker.
@pytest.mark.skipif(ANALYZE is None, reason="systemd-analyze is not installed (scripts/setup.sh installs systemd)")
def test_systemd_verifies_the_units_without_a_warning():
    p = subprocess.run([ANALYZE, "verify", str(SERVICE), str(TIMER)], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and not p.stderr.strip() and not p.stdout.strip(), p.stdout + p.stderr
    when = unit(TIMER)["Timer"]["OnCalendar"]
    p = subprocess.run([ANALYZE, "calendar", when], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr


def test_the_timer_starts_the_service_and_both_run_the_same_nightly():
    timer = unit(TIMER)
    assert timer["Timer"]["Unit"] == SERVICE.name and timer["Install"]["WantedBy"] == "timers.target"
    service = unit(SERVICE)["Service"]
    assert service["Type"] == "oneshot"
    exec_start = service["ExecStart"]
    assert "-v visreuse-results:/visreuse/results" in exec_start  # the store on a named volume
    argv = nightly_argv(exec_start)
    assert argv[:2] == [".venv/bin/visreuse", "nightly"] and "--junit" in argv
    assert argv[argv.index("--junit") + 1].startswith("results/")  # on the volume
    cron = [
        l for l in (DEPLOY / "visreuse-nightly.cron").read_text().splitlines() if l.strip() and not l.startswith("#")
    ]
    assert len(cron) == 1
    fields = cron[0].split(None, 6)
    assert re.fullmatch(r"\d+ \d+ \* \* \*", " ".join(fields[:5])) and fields[5] == "root"
    cron_argv = (
        nightly_argv(shlex.split(fields[6])[-1].split(">>")[0]) if "sh -c" in fields[6] else nightly_argv(fields[6])
    )
    service_argv = [w.replace("${VISREUSE_SPEC}", "pipeline/batch/default_spec.toml") for w in argv]
    assert cron_argv == service_argv
    assert "-v visreuse-results:/visreuse/results" in fields[6]
    assert "Environment=VISREUSE_SPEC=pipeline/batch/default_spec.toml" in SERVICE.read_text()
