"""The container and the set-up it runs, checked without a Docker engine: the Dockerfile uses
the README's set-up script and the pinned lock file, and the set-up's apt packages resolve on a
clean Debian 12 root (apt's own solver, simulated against an empty dpkg status: what a fresh
`debian:12` image would have to install, without downloading or installing anything)."""

import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SETUP = ROOT / "scripts" / "setup.sh"


def _instructions() -> list[tuple[str, str]]:
    text = (ROOT / "Dockerfile").read_text().replace("\\\n", " ")
    return [
        (m.group(1).upper(), m.group(2).strip())
        for m in (
            re.match(r"^\s*([A-Za-z]+)\s+(.*)$", line)
            for line in text.splitlines()
            if line.strip() and not line.lstrip().startswith("#")
        )
        if m
    ]


def apt_packages() -> list[str]:
    body = re.search(r"APT_PACKAGES=\(\s*(.*?)\)", SETUP.read_text(), re.S).group(1)
    return [w for line in body.splitlines() for w in line.split("#")[0].split()]


def _stages(ins) -> list[list[tuple[str, str]]]:
    stages = []
    for op, arg in ins:
        if op == "FROM":
            stages.append([])
        stages[-1].append((op, arg))
    return stages


def test_dockerfile_runs_the_setup_script_on_debian_12():
    ins = _instructions()
    assert ins[0] == ("FROM", "debian:12 AS build")
    runs = [arg for op, arg in ins if op == "RUN"]
    assert any("scripts/setup.sh" in r for r in runs)  # the README's own set-up, not a copy
    assert any(op == "COPY" for op, _ in ins)
    assert ("VOLUME", "/visreuse/results") in ins
    workdir = [arg for op, arg in ins if op == "WORKDIR"][-1]
    assert workdir == "/visreuse"  # results/ (the default --out) is the volume
    cmd = [arg for op, arg in ins if op == "CMD"][-1]
    assert "visreuse" in cmd and '"run"' in cmd
    # the set-up installs from the lock file
    assert "pip install -q -r requirements.lock" in SETUP.read_text()


def test_dependency_layers_come_before_the_source():
    # A source edit must not re-run apt and pip: the set-up's dependency mode runs on the lock,
    # pyproject and the script alone, before `COPY . .`.
    build = _stages(_instructions())[0]
    copy_all = build.index(("COPY", ". ."))
    deps = next(i for i, (op, arg) in enumerate(build) if op == "RUN" and "setup.sh --deps-only" in arg)
    assert deps < copy_all
    copied_before = " ".join(arg for op, arg in build[:deps] if op == "COPY")
    for needed in ("requirements.lock", "pyproject.toml", "scripts/setup.sh"):
        assert needed in copied_before


def test_runtime_stage_has_no_build_tools_or_test_packages():
    stages = _stages(_instructions())
    runtime = stages[-1]
    assert runtime[0] == ("FROM", "debian:12")  # a fresh base, not the build stage
    text = " ".join(arg for _, arg in runtime)
    assert "setup.sh" not in text and "build-essential" not in text
    copies = [arg for op, arg in runtime if op == "COPY" and "/visreuse /visreuse" in arg]
    assert copies and all(c.startswith("--from=pruned") for c in copies)
    pruned = " ".join(arg for stage in stages for op, arg in stage if op == "RUN" and "uninstall" in arg)
    assert "pytest" in pruned and "hypothesis" in pruned
    # results owned by the invoking user: docs/container.md documents --user, and results/ takes any user
    assert '--user "$(id -u):$(id -g)"' in (ROOT / "docs" / "container.md").read_text()
    assert any("chmod 1777 results" in arg for op, arg in runtime if op == "RUN")


def test_runtime_packages_cover_what_is_loaded_by_name():
    script = (ROOT / "scripts" / "runtime_packages.sh").read_text()
    for package in ("python3", "mesa-vulkan-drivers", "libllvm19", "libegl1", "libegl-mesa0", "libgl1-mesa-dri"):
        assert package in script
    assert {"libegl1", "libegl-mesa0"} <= set(apt_packages())  # the preview's EGL, in the set-up too


def test_dockerignore_keeps_host_builds_out_of_the_image():
    ignored = (ROOT / ".dockerignore").read_text().split()
    assert {".venv/", "build/", "results/"} <= set(ignored)


def test_every_locked_package_is_pinned_with_hashes():
    text = (ROOT / "requirements.lock").read_text().replace("\\\n", " ")
    lines = [l.split("#")[0].strip() for l in text.splitlines()]
    entries = [l.split() for l in lines if l]
    assert entries
    unhashed = [e[0] for e in entries if not any(w.startswith("--hash=sha256:") for w in e[1:])]
    assert not unhashed, f"no --hash (pip's --require-hashes mode needs one on every line): {unhashed}"
    reqs = [e[0] for e in entries]
    unpinned = [r for r in reqs if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9._\-\[\],]*==[A-Za-z0-9.+!\-]+", r)]
    assert not unpinned, f"not pinned with ==: {unpinned}"
    names = {r.split("==")[0].lower().replace("_", "-") for r in reqs}
    assert {"dask", "distributed", "numpy", "openimageio", "pytest"} <= names


def test_setup_script_parses():
    subprocess.run(["bash", "-n", str(SETUP)], check=True)


@pytest.mark.skipif(
    not shutil.which("apt-get") or "bookworm" not in Path("/etc/os-release").read_text(), reason="needs Debian 12's apt"
)
@pytest.mark.skipif(
    not list(Path("/var/lib/apt/lists").glob("*_Packages*")),
    reason="apt has no package lists (apt-get update never ran, as in the image)",
)
def test_setup_apt_packages_resolve_on_a_clean_root(tmp_path):
    packages = apt_packages()
    assert "python3-venv" in packages and "libembree-dev" in packages
    # The Dockerfile's own first layer comes before the script: resolve both together.
    first = next(arg for op, arg in _instructions() if op == "RUN" and "apt-get install" in arg and "xargs" not in arg)
    before = [w for w in first.split("--no-install-recommends", 1)[1].split("&&")[0].split()]
    empty = tmp_path / "status"
    empty.write_text("")
    p = subprocess.run(
        [
            "apt-get",
            "-s",
            "-o",
            f"Dir::State::status={empty}",
            "install",
            "--no-install-recommends",
            *before,
            *packages,
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    installs = set(re.findall(r"^Inst (\S+)", p.stdout, re.M))
    assert set(packages) <= installs, f"not installed from a clean root: {set(packages) - installs}"
