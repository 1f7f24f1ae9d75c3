"""scripts/check_repo_paths.py, which `make lint` runs: a repository path that a document or a
comment names must exist. The scanner on small texts (a missing file, module or folder is
caught; existing files, modules without .py, a module's attribute, globs and placeholders are
not), what it reads of a source (comments and docstrings, not code), and the tree."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCRIPT = ROOT / "scripts" / "check_repo_paths.py"
_spec = importlib.util.spec_from_file_location("check_repo_paths", SCRIPT)
assert _spec is not None and _spec.loader is not None
check = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(check)


def found(path: str, text: str) -> list[str]:
    return [t for _, t in check.dangling_in(path, text.splitlines())]


def test_missing_paths_and_modules_are_caught():
    text = "see core/no_such_module.py and docs/nowhere.md, and pipeline.no_such.thing, tests/vectors/none/"
    assert found("docs/x.md", text) == [
        "core/no_such_module.py",
        "docs/nowhere.md",
        "tests/vectors/none/",
        "pipeline.no_such.thing",
    ]


def test_what_exists_in_any_spelling_passes():
    text = (
        "core/ir.py (`core/ir.py:12`), pipeline/usd/ and pipeline/analysis/significance, "
        "pipeline/usd/mesh.points_per_frame, pipeline.usd.loader.load_scene, scenes/usd/*.usda, "
        "OUT/jobs/KEY/render.json, renderers/.../plugin.py, docs/spec.md#the-integral."
    )
    assert found("docs/x.md", text) == []


def test_only_comments_and_docstrings_of_a_source_are_read():
    source = 'x = "core/not_a_file.py"  # see core/also_missing.py\n"""docs/missing_doc.md"""\n'
    assert found("pipeline/x.py", source) == ["core/also_missing.py", "docs/missing_doc.md"]
    assert found("renderers/x.cpp", 'auto p = "core/not_read.cpp";  // core/missing.h\n') == ["core/missing.h"]


def test_a_backends_own_sources_are_named_from_its_folder():
    text = "// see src/gpu_frame_loop.cpp and shaders/gbuffer.comp, not src/gpu_gone.cpp\n"
    assert found("renderers/vulkan/src/x.cpp", text) == ["src/gpu_gone.cpp"]


def test_the_tree_names_no_missing_path():
    result = subprocess.run([sys.executable, str(SCRIPT)], cwd=ROOT, capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr
