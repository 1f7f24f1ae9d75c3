"""Headless Chromium for the report tests: load a page, let its scripts run, return the DOM."""

from __future__ import annotations

import shutil
import subprocess

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"


def dump_dom(url: str, profile, window: tuple[int, int] | None = None) -> str:
    """The DOM after the page's scripts ran; window: the browser window's (width, height)."""
    cmd = [
        CHROMIUM,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={profile}",
        "--virtual-time-budget=5000",
        *([f"--window-size={window[0]},{window[1]}"] if window else []),
        "--dump-dom",
        url,
    ]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=90)
    assert r.returncode == 0, r.stderr[-2000:]
    return r.stdout


def status(dom: str) -> dict[str, str]:
    """The report's status marker (viewer.js `mark`): data-* attribute -> value."""
    import re

    found = re.search(r'<div id="report-status"([^>]*)>', dom)
    assert found, "the page's script never wrote its status marker"
    return dict(re.findall(r'data-([\w-]+)="([^"]*)"', found.group(1)))
