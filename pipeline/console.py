"""Where diagnostics and progress go: stderr, never stdout (stdout is each command's output proper:
a report path, a table, JSON).

Diagnostics are stdlib `logging` records of the `pipeline`, `reports` and `renderers` loggers,
written through `tqdm.write` so a line never garbles a progress bar. `configure(verbosity)` sets
the level from -q / -v. Progress is tqdm's bar on a terminal and plain log lines elsewhere (a CI
log, a systemd journal), at most one every PLAIN_EVERY_S seconds plus the last.
"""

from __future__ import annotations

import logging
import sys
import time

PACKAGES = ("pipeline", "reports", "renderers")
PLAIN_EVERY_S = 10.0
LEVELS = {-1: logging.WARNING, 0: logging.INFO, 1: logging.DEBUG}

log = logging.getLogger("pipeline.console")


class _TqdmHandler(logging.Handler):
    def emit(self, record: logging.LogRecord) -> None:
        try:
            from tqdm import tqdm

            tqdm.write(self.format(record), file=sys.stderr)
        except Exception:  # logging must never take the command down
            self.handleError(record)


class _Formatter(logging.Formatter):
    def format(self, record: logging.LogRecord) -> str:
        prefix = "visreuse: " if record.levelno < logging.WARNING else f"visreuse: {record.levelname.lower()}: "
        return prefix + record.getMessage() + (f"\n{self.formatException(record.exc_info)}" if record.exc_info else "")


def configure(verbosity: int = 0) -> None:
    """verbosity -1 (-q): warnings and errors only, no progress; 0: also progress and summaries;
    1 (-v): also debug detail."""
    handler = _TqdmHandler()
    handler.setFormatter(_Formatter())
    for name in PACKAGES:
        logger = logging.getLogger(name)
        logger.handlers[:] = [handler]
        logger.setLevel(LEVELS[max(-1, min(1, verbosity))])
        logger.propagate = False


def progress_shown() -> bool:
    return log.isEnabledFor(logging.INFO)


class PlainProgress:
    """tqdm's update / set_postfix_str / close, as log lines: for a stderr that is not a terminal."""

    def __init__(self, total: int, desc: str, unit: str):
        self.total, self.desc, self.unit = total, desc, unit
        self.n, self.postfix, self.last, self.logged = 0, "", time.monotonic(), -1

    def update(self, n: int = 1) -> None:
        self.n += n
        if time.monotonic() - self.last >= PLAIN_EVERY_S:
            self._line()

    def set_postfix_str(self, text: str, refresh: bool = True) -> None:
        self.postfix = text

    def _line(self) -> None:
        self.last, self.logged = time.monotonic(), self.n
        log.info(
            "%s: %d/%d %s%s", self.desc, self.n, self.total, self.unit, f" ({self.postfix})" if self.postfix else ""
        )

    def close(self) -> None:
        if self.n != self.logged:  # the last count, unless update() just logged it
            self._line()


def progress(total: int, desc: str, unit: str = "job", enabled: bool = True):
    """A progress bar, a PlainProgress, or None (disabled, -q, or nothing to do)."""
    if not enabled or total <= 0 or not progress_shown():
        return None
    if not sys.stderr.isatty():
        return PlainProgress(total, desc, unit)
    from tqdm import tqdm

    return tqdm(
        total=total,
        desc=desc,
        unit=unit,
        file=sys.stderr,
        dynamic_ncols=True,
        bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}<{remaining}] {postfix}",
    )
