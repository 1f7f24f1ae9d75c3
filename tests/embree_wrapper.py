"""A wrapper script in front of the real Embree binary that changes what one method gives, for
tests of failures and regression checks: a real process that really fails, crashes its batch
worker or gives other output, not a mock. It takes the binary's job list (`--jobs FILE`) and
hands the real binary its jobs one at a time, so each can be failed, delayed or altered alone."""

from __future__ import annotations

import stat
import sys
from pathlib import Path

from render_helpers import embree

_WRAPPER = """#!{python}
import json, os, signal, subprocess, sys, tempfile, time
from pathlib import Path
REAL, FAIL, CRASH, RESEED, SCALE, FACTOR, SLEEP = {real!r}, {fail!r}, {crash!r}, {reseed!r}, {scale!r}, {factor!r}, {sleep!r}
args = sys.argv[1:]
if "--jobs" not in args:
    os.execv(REAL, [REAL, *args])
at = args.index("--jobs")
jobs = json.loads(Path(args[at + 1]).read_text())
if CRASH and any(j["method"] == CRASH for j in jobs):
    os.kill(os.getppid(), signal.SIGKILL)   # the batch worker that runs this render
    time.sleep(5)
failed = 0
PACED = "--paced" in args
args = [a for a in args if a != "--paced"]
at = args.index("--jobs")
for n, job in enumerate(jobs):
    if PACED and n and not sys.stdin.readline():   # the caller's go-ahead for the next job
        break
    if FAIL and job["method"] == FAIL:
        print("visreuse-job " + json.dumps({{"id": job["id"], "status": "started"}}), flush=True)
        print("visreuse-job " + json.dumps({{"id": job["id"], "status": "failed",
                                            "reason": "injected failure for " + FAIL}}), flush=True)
        failed += 1
        continue
    time.sleep(SLEEP)
    if RESEED and job["method"] == RESEED:
        job = dict(job, seed=job.get("seed", 0) + 7919)
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as one:
        json.dump([job], one)
    # Its status lines pass on after the scaling: the batch takes "ok" to mean the files are final.
    real = subprocess.run([REAL, *args[:at], "--jobs", one.name, *args[at + 2:]], stdin=subprocess.DEVNULL,
                          stdout=subprocess.PIPE, text=True)
    rc = real.returncode
    os.unlink(one.name)
    if rc < 0:
        print(real.stdout, end="", flush=True)
        sys.exit(128 - rc)
    failed += rc != 0
    if SCALE and job["method"] == SCALE and rc == 0:
        sys.path.insert(0, {root!r})
        from core.exr import read_exr, write_exr
        for f in sorted(Path(job["out"]).glob("frame_*.exr")):
            fr = read_exr(f)
            write_exr(f, fr.rgb * FACTOR, fr.var, fr.aux, fr.attributes)
    print(real.stdout, end="", flush=True)
sys.exit(4 if failed else 0)
"""


def install(
    folder: Path,
    monkeypatch,
    *,
    fail: str = "",
    scale: str = "",
    factor: float = 1.5,
    reseed: str = "",
    crash: str = "",
    sleep: float = 0.0,
) -> Path:
    """fail: this method's jobs fail; scale: this method's frames come out `factor` times
    brighter; reseed: this method renders with another seed (same expectation, other noise);
    crash: rendering this method kills the batch worker process that runs it; sleep: seconds
    every job waits first (to kill a batch in the middle)."""
    # The built binary, not binary(): that may already be an earlier wrapper (which would then
    # call itself).
    real = embree().built_binary()
    root = str(Path(__file__).resolve().parent.parent)
    script = folder / "visreuse-embree-wrapper"
    script.write_text(
        _WRAPPER.format(
            python=sys.executable,
            real=str(real),
            fail=fail,
            crash=crash,
            reseed=reseed,
            scale=scale,
            factor=float(factor),
            sleep=float(sleep),
            root=root,
        )
    )
    script.chmod(script.stat().st_mode | stat.S_IEXEC)
    monkeypatch.setenv("VISREUSE_EMBREE_BIN", str(script))
    return script
