"""scripts/check_function_length.py, which `make lint` runs: no function over 120 lines in
pipeline/, renderers/ or reports/. The scanner on small synthetic sources (a function one line
over is caught, one at the limit is not; namespaces, structs and control blocks are not
functions; braces in strings and comments do not count), its command line, and the tree."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCRIPT = ROOT / "scripts" / "check_function_length.py"
_spec = importlib.util.spec_from_file_location("check_function_length", SCRIPT)
assert _spec is not None and _spec.loader is not None
check = importlib.util.module_from_spec(_spec)
sys.modules["check_function_length"] = check  # dataclasses look the module up by name
_spec.loader.exec_module(check)


def c_function(name: str, lines: int, body: str = "  x += 1;\n") -> str:
    """A C++ function of exactly `lines` lines: signature, body lines, closing brace."""
    return f"int {name}(int x) {{\n" + body * (lines - 2) + "}\n"


def lengths(source: str) -> dict[str, int]:
    return {f.name: f.length for f in check.c_functions(source)}


def test_python_function_over_the_limit_is_caught_at_its_def_line():
    src = "import os\n\n\ndef short():\n    return 1\n\n\ndef long_one():\n" + "    x = 1\n" * 120
    found = check.python_functions(src)
    assert [(f.name, f.line, f.length) for f in found] == [("short", 4, 2), ("long_one", 8, 121)]
    assert [f.name for f in found if f.length > check.LIMIT] == ["long_one"]


def test_cpp_function_of_121_lines_is_caught_and_120_is_not():
    src = "#include <x>\n" + c_function("atLimit", 120) + "\n" + c_function("over", 121)
    assert lengths(src) == {"atLimit": 120, "over": 121}
    found = check.c_functions(src)
    assert [(f.name, f.line) for f in found] == [("atLimit", 2), ("over", 123)]


def test_long_namespace_struct_class_and_enum_are_not_functions():
    members = "  int a = 0;\n" * 200
    src = (
        "namespace vr {\nnamespace {\n"
        + f"struct Big {{\n{members}  int get() const {{ return a; }}\n}};\n"
        + f"class Other : public Big {{\n public:\n{members}}};\n"
        + "enum Pass {\n"
        + "  kP,\n" * 150
        + "};\n"
        + 'extern "C" {\n'
        + "int f(int);\n" * 150
        + "}\n"
        + "}  // namespace\n}  // namespace vr\n"
    )
    assert lengths(src) == {"get": 1}


def test_control_blocks_and_initialisers_belong_to_their_function():
    body = "  if (x) {\n" + "    x += 1;\n" * 130 + "  } else {\n    x = 0;\n  }\n"
    body += "  for (int i = 0; i < 3; ++i) {\n    x += i;\n  }\n  int a[2] = {1, 2};\n  return x + a[0];\n"
    src = "int f(int x) {\n" + body + "}\n"
    assert lengths(src) == {"f": 2 + body.count("\n")}


def test_braces_in_strings_comments_and_macros_are_ignored():
    src = (
        "// void commented() {\n/* } } { */\n#define OPEN {\n"
        'const char* s = "}{ \\" {";\nchar c = \'{\';\n'
        "int f(int x) {\n"
        '  const char* t = "{{{";  // }\n'
        '  auto r = R"raw(}} {)raw";\n'
        "  /* { */ return x + 1'000;\n"
        "}\n"
    )
    assert lengths(src) == {"f": 5}


def test_constructors_methods_lambdas_and_glsl_functions_are_recognised():
    src = (
        "struct A {\n  explicit A(int v) : a{v}, b(v) {\n    a += 1;\n  }\n"
        "  ~A() {}\n  int get() const noexcept {\n    return a;\n  }\n"
        "  auto sum() -> int {\n    return a + b;\n  }\n  int a, b;\n};\n"
        "void run() {\n  auto cb = [&](int x) {\n    return x;\n  };\n  cb(1);\n}\n"
        "layout(std140, binding = 0) uniform FrameBlock { int width; };\n"
        "void main() {\n  uint i = gl_GlobalInvocationID.x;\n}\n"
    )
    assert [(f.name, f.length) for f in check.c_functions(src)] == [
        ("A", 3),
        ("~A", 1),
        ("get", 3),
        ("sum", 3),
        ("run", 6),
        ("<lambda>", 3),
        ("main", 3),
    ]


def test_command_line_names_file_line_and_length(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "pass.comp").write_text("\n" + c_function("main", 125))
    (tmp_path / "ok.cpp").write_text(c_function("fine", 30))
    p = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path)], capture_output=True, text=True)
    assert p.returncode == 1, p.stdout + p.stderr
    assert p.stdout.splitlines() == [f"{tmp_path / 'sub' / 'pass.comp'}:2: main is 125 lines (limit 120)"]
    p = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path / "nothing")], capture_output=True, text=True)
    assert p.returncode == 2 and "nothing" in p.stderr


def test_the_tree_has_no_function_over_the_limit():
    offenders = check.too_long([ROOT / d for d in check.DEFAULT_FOLDERS if (ROOT / d).exists()])
    assert not offenders, "\n".join(f"{f.relative_to(ROOT)}:{fn.line}: {fn.name} {fn.length}" for f, fn in offenders)
