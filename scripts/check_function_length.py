"""Fails, naming file:line, the function and its length, for any function longer than the limit
(120 lines: the project's standard) in pipeline/, renderers/, reports/ (and core/).

Python through `ast` (a `def` from its line to its last). C++ and GLSL (.cpp .h .comp .glsl)
through a small brace scanner: comments, string and character literals and preprocessor lines
are blanked first, then each `{` is classified by the text before it (back to the previous `;`,
`{` or `}`): a function body follows a parameter list (`f(...)`, `f(...) const`, `-> T`, a
constructor's initialiser list, a lambda's `[...](...)`); a namespace, struct, class, union,
enum, extern block, initialiser or control block (if/for/while/switch/catch/else/do/try) is not.
A function's length runs from its signature's first line to its closing brace.

    python scripts/check_function_length.py [--limit N] [PATH ...]   (default: the three folders)
"""

from __future__ import annotations

import argparse
import ast
import re
import sys
from dataclasses import dataclass
from pathlib import Path

LIMIT = 120
ROOT = Path(__file__).resolve().parent.parent
# core/: the modules both pipeline/ and renderers/ import (checked where it exists).
DEFAULT_FOLDERS = ("core", "pipeline", "renderers", "reports")
C_SUFFIXES = {".cpp", ".h", ".comp", ".glsl"}
SKIPPED_DIRS = {"build", "__pycache__", ".venv", "node_modules"}


@dataclass(frozen=True)
class Function:
    name: str
    line: int  # 1-based, the signature's first line
    length: int  # lines, signature to closing brace / last statement


def python_functions(source: str, filename: str = "<string>") -> list[Function]:
    tree = ast.parse(source, filename=filename)
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            end = node.end_lineno if node.end_lineno is not None else node.lineno
            found.append(Function(node.name, node.lineno, end - node.lineno + 1))
    return sorted(found, key=lambda f: f.line)


def blank_non_code(source: str) -> str:
    """The source with comments, string/char literals and preprocessor lines replaced by spaces
    (newlines kept, so offsets and line numbers stay those of the original)."""
    out = list(source)
    n = len(source)

    def blank(a: int, b: int) -> None:
        for k in range(a, min(b, n)):
            if out[k] != "\n":
                out[k] = " "

    i = 0
    line_start = True  # only whitespace since the last newline
    while i < n:
        c = source[i]
        if c == "\n":
            line_start = True
            i += 1
            continue
        if line_start and c == "#":  # a directive, with its continuation lines
            j = i
            while j < n and not (source[j] == "\n" and source[j - 1] != "\\"):
                j += 1
            blank(i, j)
            i = j
            continue
        if not c.isspace():
            line_start = False
        if source.startswith("//", i):
            j = source.find("\n", i)
            j = n if j < 0 else j
            blank(i, j)
            i = j
        elif source.startswith("/*", i):
            j = source.find("*/", i + 2)
            j = n if j < 0 else j + 2
            blank(i, j)
            i = j
        elif (
            c == "R"
            and source.startswith('R"', i)
            and (i == 0 or not (source[i - 1].isalnum() or source[i - 1] == "_"))
        ):
            m = re.match(r'R"([^()\\\s]{0,16})\(', source[i:])
            if m is None:
                i += 1
                continue
            close = source.find(")" + m.group(1) + '"', i + m.end())
            j = n if close < 0 else close + len(m.group(1)) + 2
            blank(i + 2, j - 1)
            i = j
        elif c == '"' or (c == "'" and (i == 0 or not source[i - 1].isalnum())):  # not a digit separator
            j = i + 1
            while j < n and source[j] != c and source[j] != "\n":
                j += 2 if source[j] == "\\" else 1
            blank(i + 1, j)
            i = j + 1
        else:
            i += 1
    return "".join(out)


_AGGREGATE = re.compile(r"^(template\s*<.*>\s*)?(typedef\s+)?(namespace|struct|class|union|enum|extern)\b", re.S)
_LABELS = re.compile(r"^\s*((public|private|protected)\s*:\s*)+")
_CONTROL_TAIL = re.compile(r"\b(else|do|try)\s*$")
_AFTER_PARAMS = re.compile(
    r"\)\s*((const|noexcept|override|final|mutable|volatile|&&|&)\s*)*(->\s*[\w:<>,\s*&]+)?$",
)
_CTOR_INIT = re.compile(r"\)\s*(noexcept\s*)?:(?!:)")
_NOT_FUNCTIONS = {"if", "for", "while", "switch", "catch", "sizeof", "return", "decltype", "alignof"}


def _matching_open(text: str, close: int) -> int:
    depth = 0
    for k in range(close, -1, -1):
        if text[k] == ")":
            depth += 1
        elif text[k] == "(":
            depth -= 1
            if depth == 0:
                return k
    return -1


def classify_header(header: str) -> str | None:
    """The function's name if a `{` after `header` opens a function body, else None."""
    h = " ".join(header.split())
    h = re.sub(r"^(\{\}\s*)+", "", _LABELS.sub("", h))  # a block closed before it (namespace, if)
    if not h or _AGGREGATE.match(h) or _CONTROL_TAIL.search(h):
        return None
    init = _CTOR_INIT.search(h)  # a constructor's `(...) : a(x), b{y}`
    m = _AFTER_PARAMS.search(h)
    if init is not None:
        if not re.search(r"[)}]\s*$", h):  # `A(int v) : a{`: an initialiser's brace, not the body
            return None
        close = init.start()
    elif m is not None:
        close = m.start()
    else:
        return None
    opened = _matching_open(h, close)
    if opened < 0:
        return None
    before = h[:opened].rstrip()
    if before.endswith("]"):
        return "<lambda>"
    name = re.search(r"(operator\s*\S+|~?[A-Za-z_]\w*)$", before)
    if name is None or name.group(1) in _NOT_FUNCTIONS:
        return None
    if "=" in re.sub(r"operator\s*\S+|\([^()]*\)|<[^<>]*>", "", before):  # `x = f(...) {`: not a signature
        return None
    return name.group(1)


def _opens_statement_block(header: str) -> bool:
    """A namespace, aggregate, extern or control block (or a bare scope), as opposed to a braced
    initialiser inside a longer header (`: a{1}, b{2} {`, `T x{...};`, `= {...}`)."""
    h = re.sub(r"^(\{\}\s*)+", "", _LABELS.sub("", " ".join(header.split())))
    return not h or bool(_AGGREGATE.match(h) or _CONTROL_TAIL.search(h) or re.search(r"\)\s*$", h))


def c_functions(source: str) -> list[Function]:
    code = blank_non_code(source)
    line_of = [0] * (len(code) + 1)
    line = 1
    for k, ch in enumerate(code):
        line_of[k] = line
        if ch == "\n":
            line += 1
    line_of[len(code)] = line

    @dataclass
    class Open:
        name: str | None  # a function's name, else None
        statement: bool  # closing it ends the header it was in
        origin: int  # where its header starts
        header: str  # that header, inner initialisers collapsed to {}
        parens: int  # the enclosing parenthesis depth (a lambda inside a call's arguments)

    found: list[Function] = []
    stack: list[Open] = []
    parens = 0
    origin = 0  # where the text before the next `{` starts
    parts: list[str] = []  # that text up to `start`, inner initialisers collapsed
    start = 0
    for k, ch in enumerate(code):
        if ch == "{":
            header = "".join(parts) + code[start:k]
            name = classify_header(header)
            stack.append(Open(name, name is not None or _opens_statement_block(header), origin, header, parens))
            parens, origin, parts, start = 0, k + 1, [], k + 1
        elif ch == "}":
            if not stack:
                origin, parts, start = k + 1, [], k + 1
                continue
            block = stack.pop()
            parens = block.parens
            if block.name is not None:
                first = block.origin + len(code[block.origin :]) - len(code[block.origin :].lstrip())
                label = _LABELS.match(code[first:])
                first += label.end() if label else 0
                found.append(Function(block.name, line_of[first], line_of[k] - line_of[first] + 1))
            if block.statement:
                origin, parts, start = k + 1, [], k + 1
            else:
                origin, parts, start = block.origin, [block.header, "{}"], k + 1
        elif ch == "(":
            parens += 1
        elif ch == ")":
            parens = max(0, parens - 1)
        elif ch == ";" and parens == 0:  # not a for's
            origin, parts, start = k + 1, [], k + 1
    return sorted(found, key=lambda f: f.line)


def functions_in(path: Path) -> list[Function]:
    text = path.read_text(encoding="utf-8", errors="replace")
    if path.suffix == ".py":
        return python_functions(text, str(path))
    return c_functions(text)


def source_files(paths: list[Path]) -> list[Path]:
    files = []
    for p in paths:
        if p.is_file():
            files.append(p)
            continue
        for f in sorted(p.rglob("*")):
            if f.is_file() and (f.suffix == ".py" or f.suffix in C_SUFFIXES):
                if not SKIPPED_DIRS.intersection(f.relative_to(p).parts[:-1]):
                    files.append(f)
    return files


def too_long(paths: list[Path], limit: int = LIMIT) -> list[tuple[Path, Function]]:
    return [(f, fn) for f in source_files(paths) for fn in functions_in(f) if fn.length > limit]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--limit", type=int, default=LIMIT)
    ap.add_argument("paths", nargs="*", type=Path)
    args = ap.parse_args(argv)
    paths = args.paths or [ROOT / d for d in DEFAULT_FOLDERS if (ROOT / d).exists()]
    missing = [str(p) for p in paths if not p.exists()]
    if missing:
        print(f"check_function_length: no such path: {', '.join(missing)}", file=sys.stderr)
        return 2
    found = too_long(paths, args.limit)
    for f, fn in found:
        shown = f.relative_to(ROOT) if f.is_relative_to(ROOT) else f
        print(f"{shown}:{fn.line}: {fn.name} is {fn.length} lines (limit {args.limit})")
    if found:
        print(f"{len(found)} function(s) over {args.limit} lines: split them", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
