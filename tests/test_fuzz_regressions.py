"""Inputs the interchange fuzzer (tests/fuzz/run.sh) found, replayed on the real binary: each
must end in a clean, named error (exit 3), never a crash or a signal."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent / "fuzz"))
from make_corpus import unpack  # noqa: E402
from render_helpers import embree  # noqa: E402

CRASHES = sorted((Path(__file__).parent / "fuzz" / "crashes").glob("*"))


@pytest.mark.parametrize("path", CRASHES, ids=[p.name for p in CRASHES])
def test_fuzzer_finding_is_a_clean_error(tmp_path, path):
    header, blob = unpack(path.read_bytes())
    (tmp_path / "scene.json").write_bytes(header)
    (tmp_path / "scene.bin").write_bytes(blob)
    p = subprocess.run(
        [str(embree().binary()), "--scene", str(tmp_path), "--method", "restir", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode == 3, (p.returncode, p.stderr)
    assert "visreuse-embree:" in p.stderr
