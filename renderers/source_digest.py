"""The digest of the sources a backend renders with, for its version() string: the batch's cache keys
hold the version (pipeline/batch/jobs.py: job_key), so a change of those sources gives new keys instead
of reusing renders of the old code.

The same digest as the native binaries' (renderers/native_common/write_source_digest.cmake): SHA-256 over
the lines "<path>\\t<SHA-256 of the file's bytes>\\n" of the files' paths relative to the root, in sorted
order; its first 12 hex digits. Relative paths: the same sources give the same digest in any checkout.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable
from pathlib import Path

DIGITS = 12


def source_files(root: Path, patterns: Iterable[str]) -> list[str]:
    """The files under `root` matching the glob `patterns`, as sorted POSIX paths relative to it."""
    found = {p.relative_to(root).as_posix() for pattern in patterns for p in root.glob(pattern) if p.is_file()}
    return sorted(found)


def source_digest(root: Path, paths: Iterable[str]) -> str:
    """The digest of the files `paths` (relative to `root`)."""
    listing = "".join(f"{rel}\t{hashlib.sha256((root / rel).read_bytes()).hexdigest()}\n" for rel in sorted(paths))
    return hashlib.sha256(listing.encode()).hexdigest()[:DIGITS]
