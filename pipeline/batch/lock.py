"""One run at a time on a results folder: a run holds an exclusive lock (fcntl.flock) on
OUT/.visreuse-run.lock for as long as it writes jobs, interchanges, the store and reports there.
The lock file says who holds it (pid, host, start time), so a second run can say whom it waits
for, or, with wait=False, refuse naming them. The kernel drops the lock when its holder dies
(SIGKILL included): a killed run never leaves the folder locked."""

from __future__ import annotations

import fcntl
import json
import os
import platform
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import UTC, datetime
from pathlib import Path

NAME = ".visreuse-run.lock"
NO_DETAILS = "another run (no details)"


class ResultsFolderBusy(RuntimeError):
    """Another run holds the results folder and we were told not to wait."""


def _holder(fd: int) -> str:
    try:
        os.lseek(fd, 0, os.SEEK_SET)
        info = json.loads(os.read(fd, 4096).decode() or "{}")
    except (OSError, ValueError):
        info = {}
    if not info:
        return NO_DETAILS
    return f"pid {info.get('pid')} on {info.get('host')}, started {info.get('started')}" + (
        f" ({info['command']})" if info.get("command") else ""
    )


def _holder_when_written(fd: int, tries: int = 20, pause: float = 0.05) -> str:
    """The holder's details; a run that has just taken the lock writes them a moment later (the
    lock comes first), so an empty file is read again for up to tries x pause seconds."""
    holder = _holder(fd)
    for _ in range(tries):
        if holder != NO_DETAILS:
            break
        time.sleep(pause)
        holder = _holder(fd)
    return holder


@contextmanager
def results_lock(out_root: str | Path, wait: bool = True, say=None) -> Iterator[Path]:
    """Hold the results folder's lock for the body. say(text): where the waiting message goes
    (default stderr)."""
    out_root = Path(out_root)
    out_root.mkdir(parents=True, exist_ok=True)
    path = out_root / NAME
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _holder_when_written(fd)
            if not wait:
                raise ResultsFolderBusy(
                    f"results folder {out_root} is in use by {holder} "
                    f"(lock {path}); run again when it ends, or without --no-wait "
                    f"to wait for it"
                ) from None
            (say or (lambda t: print(t, file=sys.stderr, flush=True)))(
                f"visreuse: waiting for results folder {out_root}: in use by {holder}"
            )
            fcntl.flock(fd, fcntl.LOCK_EX)
        info = {
            "pid": os.getpid(),
            "host": platform.node(),
            "started": datetime.now(UTC).isoformat(timespec="seconds"),
            "command": " ".join(sys.argv[:3]),
        }
        os.ftruncate(fd, 0)
        os.lseek(fd, 0, os.SEEK_SET)
        os.write(fd, json.dumps(info).encode())
        yield path
    finally:
        os.close(fd)  # releases the lock
