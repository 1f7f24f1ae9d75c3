"""Backend versions carry the digest of the sources that render the pixels (renderers/source_digest.py,
renderers/native_common/source_digest.cmake), and the batch's cache key holds the version
(pipeline/batch/jobs.py: job_key): after a change of those sources a batch renders again instead of
reusing its stale renders."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from core.provenance import ROOT
from pipeline.batch.jobs import job_key
from renderers.base import Job
from renderers.mitsuba import plugin as mitsuba
from renderers.source_digest import source_digest, source_files

SCRIPT = ROOT / "renderers" / "native_common" / "write_source_digest.cmake"
# (build folder, binary, its source folders besides renderers/native_common/)
NATIVE = [
    ("embree", "visreuse-embree", ["renderers/embree/src"]),
    ("vulkan", "visreuse-vulkan", ["renderers/vulkan/src", "renderers/vulkan/shaders"]),
]
needs_cmake = pytest.mark.skipif(shutil.which("cmake") is None, reason="cmake is not installed")


def run_digest_script(manifest: Path, output: Path) -> str:
    """The digest write_source_digest.cmake computes for `manifest`, read back from its `output`."""
    subprocess.run(
        ["cmake", f"-DMANIFEST={manifest}", f"-DOUTPUT={output}", "-P", str(SCRIPT)],
        check=True,
        capture_output=True,
        timeout=60,
    )
    found = re.search(r'return "([0-9a-f]{12})"', output.read_text())
    assert found, output.read_text()
    return found.group(1)


def built_manifest(folder: str, binary: str) -> tuple[Path, Path, list[str]]:
    """(the built binary, its build-written source list, that list's lines); a skip where the binary
    is not built."""
    exe = ROOT / "build" / folder / binary
    manifest = ROOT / "build" / folder / "source_digest" / binary / "sources.txt"
    if not exe.exists():
        pytest.skip(f"{exe} is not built")
    assert manifest.exists(), f"{exe} is built, without its source list {manifest}: cmake --build build"
    return exe, manifest, manifest.read_text().splitlines()


@needs_cmake
@pytest.mark.parametrize(("folder", "binary", "dirs"), NATIVE)
def test_native_version_names_the_digest_of_its_sources(tmp_path, folder, binary, dirs):
    exe, manifest, lines = built_manifest(folder, binary)
    version = subprocess.run([str(exe), "--version"], capture_output=True, text=True, timeout=60).stdout.strip()
    shape = re.fullmatch(r"0\.1\.0\+src\.([0-9a-f]{12}) \((Embree [0-9.]+|Vulkan compute; .+)\)", version)
    assert shape, version
    digest = run_digest_script(manifest, tmp_path / "source_digest.cpp")
    assert shape.group(1) == digest, f"{binary} is older than its sources: cmake --build build"
    # The Python digest is the same scheme (the Mitsuba plugin's).
    assert source_digest(Path(lines[0]), lines[1:]) == digest


@pytest.mark.parametrize(("folder", "binary", "dirs"), NATIVE)
def test_native_source_list_holds_every_source(folder, binary, dirs):
    _, _, lines = built_manifest(folder, binary)
    root, listed = Path(lines[0]), set(lines[1:])
    folders = [*dirs, "renderers/native_common"]
    expected = {p.relative_to(root).as_posix() for d in folders for p in (root / d).iterdir() if p.is_file()}
    expected |= {"core/method_table.json", "renderers/CMakeLists.txt", f"renderers/{folder}/CMakeLists.txt"}
    assert "renderers/native_common/write_source_digest.cmake" in expected
    assert sorted(expected - listed) == []
    assert lines[1:] == sorted(listed)


@needs_cmake
def test_digest_script_follows_bytes_and_rewrites_only_on_change(tmp_path):
    (tmp_path / "src").mkdir()
    (tmp_path / "src" / "a.cpp").write_text("int a = 1;\n")
    (tmp_path / "src" / "b.h").write_text("#pragma once\n")
    manifest = tmp_path / "sources.txt"
    manifest.write_text(f"{tmp_path}\nsrc/a.cpp\nsrc/b.h\n")
    output = tmp_path / "build" / "source_digest.cpp"
    first = run_digest_script(manifest, output)
    assert first == source_digest(tmp_path, ["src/a.cpp", "src/b.h"])
    os.utime(output, ns=(10**18, 10**18))
    assert run_digest_script(manifest, output) == first
    assert output.stat().st_mtime_ns == 10**18  # unchanged digest: nothing to recompile
    (tmp_path / "src" / "b.h").write_text("#pragma once \n")
    assert run_digest_script(manifest, output) != first
    assert output.stat().st_mtime_ns != 10**18


class FakeModule:
    def __init__(self, version: str):
        self.__version__ = version


def mitsuba_version(monkeypatch, root: Path) -> str:
    """The Mitsuba plugin's version() with its sources read under `root` (Mitsuba itself faked)."""
    monkeypatch.setattr(mitsuba.MitsubaRenderer, "_env", lambda self: (FakeModule("3.x"), FakeModule("1.x"), "v", ""))
    monkeypatch.setattr(mitsuba, "SOURCE_ROOT", root)
    return mitsuba.MitsubaRenderer().version()


def copy_pixel_sources(to: Path) -> Path:
    for rel in source_files(ROOT, mitsuba.PIXEL_SOURCES):
        (to / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(ROOT / rel, to / rel)
    return to


@pytest.mark.parametrize("edited", ["renderers/mitsuba/passes.py", "core/emitters.py", "core/method_table.json"])
def test_mitsuba_version_follows_its_sources(tmp_path, monkeypatch, edited):
    before = copy_pixel_sources(tmp_path / "before")
    version = mitsuba_version(monkeypatch, before)
    assert re.fullmatch(r"0\.1\.0\+src\.[0-9a-f]{12} \(Mitsuba 3\.x, Dr\.Jit 1\.x, v\)", version), version
    assert mitsuba_version(monkeypatch, ROOT) == version  # paths relative to the root: any checkout
    after = copy_pixel_sources(tmp_path / "after")
    (after / edited).write_bytes((after / edited).read_bytes() + b" ")
    assert mitsuba_version(monkeypatch, after) != version
    # Once per process: the plugin does not read its sources again for every job.
    (before / edited).write_bytes(b"")
    assert mitsuba_version(monkeypatch, before) == version


def test_pixel_sources_cover_the_backend_and_the_method_table():
    listed = set(source_files(ROOT, mitsuba.PIXEL_SOURCES))
    assert {"renderers/mitsuba/plugin.py", "renderers/mitsuba/passes.py", "core/method_table.json"} <= listed
    assert {p.relative_to(ROOT).as_posix() for p in (ROOT / "core").glob("*.py")} <= listed


def test_job_key_follows_the_backend_version():
    job = Job(scene="s.usda", backend="embree", method="restir", out="")
    old, new = "0.1.0+src.1a2b3c4d5e6f (Embree 3.13.5)", "0.1.0+src.6f5e4d3c2b1a (Embree 3.13.5)"
    assert job_key("h", job, old) != job_key("h", job, new)
    assert job_key("h", job, old) == job_key("h", job, old)
