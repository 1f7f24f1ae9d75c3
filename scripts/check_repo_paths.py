"""Every repository path a document or a comment names must exist (`make lint`).

Scans the Markdown documents and the comments and docstrings of the sources (Python, C++, GLSL,
CMake, shell, TOML) for tokens that look like repository paths: a top-level folder of this
repository followed by `/` and more (`pipeline/usd/loader.py`, `tests/vectors/`), and dotted
module names of its packages (`pipeline.usd.loader.load_scene`). Globs (`scenes/usd/*.usda`) must
match something; `...` and placeholders in capitals (`OUT/jobs/KEY`) are not paths. Prints `file:line: path` for each that
does not exist and exits 1 if any.
"""

from __future__ import annotations

import glob
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TOP = ("core", "pipeline", "renderers", "reports", "scenes", "tests", "docs", "bench", "scripts", "deploy", ".ci")
# a path token: a top-level folder, then path characters; it ends before punctuation that closes it
_TOP = "|".join(re.escape(t) for t in TOP)
PATH = re.compile(r"(?<![\w./-])((?:" + _TOP + r")/[\w./*\-+\[\]]*)")
# inside a backend's folder (renderers/NAME/...), its own sources named from there: src/x.cpp
BACKEND_RELATIVE = re.compile(r"(?<![\w./-])((?:src|shaders)/[\w./*\-]+)")
# a dotted module path of the project's packages (`pipeline.usd.loader.load_scene`)
MODULE = re.compile(r"(?<![\w./-])((?:core|pipeline|renderers|reports)(?:\.[a-z_][a-z0-9_]*)+)")
COMMENT = {
    ".py": re.compile(r"#(.*)$|(\"\"\"|''')"),
    ".cpp": re.compile(r"//(.*)$"),
    ".h": re.compile(r"//(.*)$"),
    ".comp": re.compile(r"//(.*)$"),
    ".glsl": re.compile(r"//(.*)$"),
    ".txt": re.compile(r"#(.*)$"),
    ".sh": re.compile(r"#(.*)$"),
    ".toml": re.compile(r"#(.*)$"),
}
# third-party data kept as published, and this checker's own test (it plants missing paths)
SKIP = ("tests/corpus/", "tests/test_repo_paths.py")


def tracked() -> list[str]:
    out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    return [p for p in out.splitlines() if not p.startswith(SKIP)]


def texts(path: str, lines: list[str]):
    """(line number, text to scan): a document whole; a source's comments and docstrings."""
    suffix = Path(path).suffix
    if suffix == ".md" or Path(path).name in ("Makefile", "Dockerfile"):
        yield from enumerate(lines, 1)
        return
    pattern = COMMENT.get(suffix) or (COMMENT[".txt"] if Path(path).name == "CMakeLists.txt" else None)
    if pattern is None:
        return
    in_doc = False
    for n, line in enumerate(lines, 1):
        if suffix == ".py":
            quotes = line.count('"""') + line.count("'''")
            if in_doc or quotes:
                yield n, line
            if quotes % 2:
                in_doc = not in_doc
            if not in_doc and "#" in line:
                yield n, line[line.index("#") :]
            continue
        m = pattern.search(line)
        if m and m.group(1):
            yield n, m.group(1)


def exists(token: str) -> bool:
    token = token.rstrip(".,:;)]`'\"")
    token = re.sub(r":\d+$", "", token).split("#", 1)[0]
    if "..." in token or re.search(r"/[A-Z][A-Z_]+(/|$)", token) or "{" in token:
        return True  # an elision or a placeholder (OUT/jobs/KEY)
    if any(c in token for c in "*[?"):
        return bool(glob.glob(str(ROOT / token)))
    if (ROOT / token).exists() or (ROOT / f"{token}.py").exists():
        return True  # a file, a folder, or a module named without .py
    stem, _, _ = token.rpartition(".")  # a module's attribute: pipeline/usd/mesh.points_per_frame
    return bool(stem) and "/" in stem and (ROOT / f"{stem}.py").exists()


def module_exists(dotted: str) -> bool:
    """Whether a dotted name starts with a module or package of the repository (its first two
    parts at least: `pipeline.usd.loader.load_scene` -> pipeline/usd/loader.py)."""
    parts = dotted.split(".")
    for k in range(len(parts), 1, -1):
        base = ROOT.joinpath(*parts[:k])
        if base.with_suffix(".py").exists() or (base / "__init__.py").exists():
            return True
    return False


def dangling(path: str) -> list[tuple[int, str]]:
    try:
        lines = (ROOT / path).read_text(errors="replace").splitlines()
    except (OSError, UnicodeDecodeError):
        return []
    return dangling_in(path, lines)


def dangling_in(path: str, lines: list[str]) -> list[tuple[int, str]]:
    """(line number, path) of each repository path the text of file `path` names that does not exist."""
    out = []
    for n, text in texts(path, lines):
        for m in PATH.finditer(text):
            token = m.group(1)
            if token.rstrip("/.") in TOP:
                continue
            if not exists(token):
                out.append((n, token.rstrip(".,:;)]`'\"")))
        for m in MODULE.finditer(text):
            if not module_exists(m.group(1).rstrip(".")):
                out.append((n, m.group(1)))
        parts = Path(path).parts
        if len(parts) > 2 and parts[0] == "renderers":
            base = "/".join(parts[:2])
            for m in BACKEND_RELATIVE.finditer(text):
                if not exists(f"{base}/{m.group(1)}"):
                    out.append((n, m.group(1).rstrip(".,:;)]`'\"")))
    return out


def main() -> int:
    found = [(p, n, t) for p in tracked() for n, t in dangling(p)]
    for p, n, t in found:
        print(f"{p}:{n}: {t}")
    if found:
        print(f"{len(found)} repository path(s) named in docs or comments do not exist", file=sys.stderr)
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
