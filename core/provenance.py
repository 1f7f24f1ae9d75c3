"""Where a result came from: git revision, host, package versions (for render.json and the store)."""

from __future__ import annotations

import functools
import platform
import subprocess
from importlib import metadata
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


@functools.lru_cache(maxsize=1)
def git_revision() -> str:
    """HEAD's hash, with '+dirty' when tracked files differ from it; 'unknown' outside git."""
    try:
        rev = subprocess.run(
            ["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(ROOT), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=10,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return (rev or "unknown") + ("+dirty" if dirty and rev else "")


def _git(root: Path, *args: str) -> subprocess.CompletedProcess | None:
    try:
        return subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return None


def commits_between(before: str | None, after: str | None, root: Path = ROOT, limit: int = 50) -> dict:
    """What changed in the code between two recorded revisions (git_revision's strings, '+dirty'
    allowed): {"before", "after" (the hashes), "dirty" (either had uncommitted changes),
    "range" ("A..B" in short hashes), "known" (both are commits of root's history), "commits"
    ([(short hash, subject)], newest first, at most `limit`), "count", "note" (why there is no
    list, or what else to know)}."""
    clean = [(r or "unknown").removesuffix("+dirty") for r in (before, after)]
    out: dict = {
        "before": clean[0],
        "after": clean[1],
        "dirty": any((r or "").endswith("+dirty") for r in (before, after)),
        "range": f"{clean[0][:12]}..{clean[1][:12]}",
        "known": False,
        "commits": [],
        "count": 0,
        "note": "",
    }
    absent = [r for r in dict.fromkeys(clean) if r == "unknown" or not _is_commit(root, r)]
    if absent:
        out["note"] = f"not in this checkout's history: {', '.join(a[:12] for a in absent)}"
        return out
    out["known"] = True
    if clean[0] == clean[1]:
        out["note"] = (
            "the same commit, with uncommitted changes (+dirty) git cannot list"
            if out["dirty"]
            else "the same commit: what changed is outside the code (a library, driver, compiler or machine)"
        )
        return out
    log = _git(root, "log", f"--max-count={limit}", "--format=%h%x09%s", f"{clean[0]}..{clean[1]}")
    count = _git(root, "rev-list", "--count", f"{clean[0]}..{clean[1]}")
    out["commits"] = [tuple(line.split("\t", 1)) for line in (log.stdout if log else "").splitlines() if "\t" in line]
    out["count"] = int(count.stdout.strip() or 0) if count and count.returncode == 0 else len(out["commits"])
    if not out["count"]:
        back = _git(root, "rev-list", "--count", f"{clean[1]}..{clean[0]}")
        n = back.stdout.strip() if back and back.returncode == 0 else "?"
        out["note"] = f"no commit from the first to the second: the second lacks {n} commit(s) of the first"
    elif out["count"] > len(out["commits"]):
        out["note"] = f"the newest {len(out['commits'])} of {out['count']} commits"
    return out


def _is_commit(root: Path, rev: str) -> bool:
    r = _git(root, "cat-file", "-e", f"{rev}^{{commit}}")
    return r is not None and r.returncode == 0


def host() -> str:
    return f"{platform.node()} {platform.machine()} {platform.system()} {platform.release()}"


def package_versions(
    names=(
        "numpy",
        "usd-core",
        "OpenImageIO",
        "colour-science",
        "pandas",
        "mitsuba",
        "pyvista",
        "flip-evaluator",
        "visreuse",
    ),
) -> dict[str, str]:
    out = {"python": platform.python_version()}
    for n in names:
        try:
            out[n] = metadata.version(n)
        except metadata.PackageNotFoundError:
            out[n] = "missing"
    return out
