"""The layering docs/architecture.md draws: core/ imports nothing of pipeline/ or renderers/, and
renderers/ import nothing of pipeline/ (a backend reads the interchange, never USD), so the
import graph between the three has no cycle. Read from the source (every import statement,
top level or inside a function), not from what happens to be imported at run time."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _imports(path: Path, root: Path) -> set[str]:
    """Absolute names of the modules a file imports (relative imports resolved)."""
    package = list(path.relative_to(root).with_suffix("").parts[:-1])
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            found.add(".".join(base + ([node.module] if node.module else [])))
    return found


def _offenders(folder: str, forbidden: tuple[str, ...], root: Path = ROOT) -> list[str]:
    out = []
    for path in sorted((root / folder).rglob("*.py")):
        for name in sorted(_imports(path, root)):
            if name.split(".")[0] in forbidden:
                out.append(f"{path.relative_to(root)} imports {name}")
    return out


def test_core_imports_neither_pipeline_nor_renderers():
    assert _offenders("core", ("pipeline", "renderers", "reports", "pxr")) == []


def test_renderers_import_no_pipeline_and_no_usd():
    assert _offenders("renderers", ("pipeline", "reports", "pxr")) == []


def test_the_scanner_sees_function_level_and_relative_imports(tmp_path):
    # a planted import inside a function, and a relative one climbing out of renderers/
    (tmp_path / "renderers").mkdir()
    (tmp_path / "renderers" / "probe.py").write_text(
        "def f():\n    from pipeline.usd.loader import load_scene\n\nfrom ..pipeline import plan\nfrom . import base\n"
    )
    assert _offenders("renderers", ("pipeline",), tmp_path) == [
        "renderers/probe.py imports pipeline",
        "renderers/probe.py imports pipeline.usd.loader",
    ]
