"""Write a benchmark's figures into bench/README.md as its own `## TITLE` section: a rerun
replaces that section only, and sections written by others are left as they are."""

from __future__ import annotations

from pathlib import Path

README = Path(__file__).resolve().parents[2] / "bench" / "README.md"


def replace_section(title: str, body: str, readme: Path = README) -> None:
    text = readme.read_text() if readme.exists() else "# Benchmarks\n"
    lines = text.splitlines()
    head = f"## {title}"
    section = [head, "", *body.strip("\n").splitlines(), ""]
    if head in lines:
        start = lines.index(head)
        end = next((i for i in range(start + 1, len(lines)) if lines[i].startswith("## ")), len(lines))
        lines[start:end] = section
    else:
        if lines and lines[-1].strip():
            lines.append("")
        lines += section
    readme.write_text("\n".join(lines).rstrip("\n") + "\n")
