"""A wrapper script in front of the real Embree binary that changes what one method gives, for
tests of failures and regression checks: a real process that really fails, crashes its batch
worker or gives other output, not a mock."""
from __future__ import annotations

import stat
import sys
from pathlib import Path

from render_helpers import embree

# Run after the real binary: multiply every frame's RGB in the output folder by a factor.
_SCALE = """
import sys
from pathlib import Path
from pipeline.metrics.images import read_exr, write_exr
for f in sorted(Path(sys.argv[1]).glob("frame_*.exr")):
    fr = read_exr(f)
    write_exr(f, fr.rgb * float(sys.argv[2]), fr.var, fr.aux, fr.attributes)
"""


def install(folder: Path, monkeypatch, *, fail: str = "", scale: str = "", factor: float = 1.5,
            reseed: str = "", crash: str = "", sleep: float = 0.0) -> Path:
    """fail: this method exits non-zero; scale: this method's frames come out `factor` times
    brighter; reseed: this method renders with another seed (same expectation, other noise);
    crash: rendering this method kills the batch worker process that runs it; sleep: seconds
    every render waits first (to kill a batch in the middle)."""
    # The built binary, not binary(): that may already be an earlier wrapper (which would then
    # call itself).
    real = embree().built_binary()
    helper = folder / "scale_frames.py"
    helper.write_text(_SCALE)
    script = folder / "visreuse-embree-wrapper"
    script.write_text(f"""#!/usr/bin/env bash
args=("$@")
for i in "${{!args[@]}}"; do
  [ "${{args[$i]}}" = "--method" ] && method="${{args[$((i + 1))]}}"
  [ "${{args[$i]}}" = "--out" ] && out="${{args[$((i + 1))]}}"
done
if [ -n "{fail}" ] && [ "$method" = "{fail}" ]; then echo "injected failure for $method" >&2; exit 4; fi
if [ -n "{crash}" ] && [ "$method" = "{crash}" ]; then kill -KILL $PPID; sleep 5; fi
sleep {sleep}
if [ -n "{reseed}" ] && [ "$method" = "{reseed}" ]; then
  for i in "${{!args[@]}}"; do [ "${{args[$i]}}" = "--seed" ] && args[$((i + 1))]=$((args[$((i + 1))] + 7919)); done
fi
"{real}" "${{args[@]}}" || exit $?
if [ -n "{scale}" ] && [ "$method" = "{scale}" ]; then "{sys.executable}" "{helper}" "$out" {factor}; fi
""")
    script.chmod(script.stat().st_mode | stat.S_IEXEC)
    monkeypatch.setenv("VISREUSE_EMBREE_BIN", str(script))
    return script
