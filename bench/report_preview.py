"""Time the report's pyvista scene preview for the bundled scenes (what a default run's report
previews), optionally against an older revision's reports/ package, interleaved:

    .venv/bin/python bench/report_preview.py [--repeats 3] [--against DIR]

DIR holds an older revision's packages, e.g. `mkdir DIR && git archive REV reports pipeline
renderers | tar -x -C DIR`. Each timing runs in a fresh interpreter (as the report does), and
prints the median over the repeats."""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENES = sorted(p.stem for p in (ROOT / "scenes" / "usd").glob("*.usda"))
CHILD = """
import sys, time
from pathlib import Path
from reports.sections import preview
out, scenes = Path(sys.argv[1]), [Path(a) for a in sys.argv[2:]]
t = time.perf_counter()
items = [(str(s), out / f"{s.stem}.png") for s in scenes]
if hasattr(preview, "preview_all"):
    reasons = preview.preview_all(items)
else:  # revisions before one process for every scene
    reasons = [preview.preview(s, o) for s, o in items]
assert not any(reasons), reasons
print(time.perf_counter() - t)
"""


def once(tree: Path) -> float:
    with tempfile.TemporaryDirectory() as out:
        env = dict(os.environ, PYTHONPATH=str(tree))
        scenes = [str(ROOT / "scenes" / "usd" / f"{s}.usda") for s in SCENES]
        r = subprocess.run(
            [sys.executable, "-c", CHILD, out, *scenes], env=env, cwd=tree, capture_output=True, text=True, check=True
        )
        return float(r.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--against", type=Path, help="an older revision's packages (see the module doc)")
    args = ap.parse_args()
    trees = {"this tree": ROOT} | ({"against": args.against.resolve()} if args.against else {})
    times: dict[str, list[float]] = {name: [] for name in trees}
    for _ in range(args.repeats):
        for name, tree in trees.items():
            times[name].append(once(tree))
    print(f"{len(SCENES)} scenes: {', '.join(SCENES)}")
    for name, t in times.items():
        print(f"{name}: median {statistics.median(t):.1f} s over {len(t)} ({', '.join(f'{x:.1f}' for x in t)})")
    if args.against:
        ratio = statistics.median(times["against"]) / statistics.median(times["this tree"])
        print(f"against / this tree: {ratio:.2f}x")


if __name__ == "__main__":
    main()
