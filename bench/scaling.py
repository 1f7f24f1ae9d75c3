"""Benchmark (not a test): `visreuse bench --readme` as a script, writing its tables into
bench/README.md ("Scaling" section). See pipeline/scaling/ and pipeline/commands/bench.py.

    .venv/bin/python bench/scaling.py [--quick] [--out DIR] [--backends embree,vulkan,mitsuba]
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from pipeline.cli import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main(["bench", "--readme", *sys.argv[1:]]))
