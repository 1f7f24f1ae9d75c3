"""A spec or scene path from a user is data: it is read, never run, and nothing is written
outside --out. A real batch (Embree, tiny) with a scene from another folder, a traversal-shaped
scene name and a scene whose file name looks like a path segment."""

import os
import shutil
from pathlib import Path

from pipeline.batch import spec as spec_mod
from pipeline.batch.run import run_batch

ROOT = Path(__file__).resolve().parents[1]


def files_under(folder: Path) -> set[Path]:
    return {Path(d) / f for d, _, fs in os.walk(folder) for f in fs}


def test_scene_and_spec_paths_write_only_under_out(tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    shutil.copy(ROOT / "scenes/usd/cornell.usda", elsewhere / "..cornell.usda")
    out = tmp_path / "out"
    spec = spec_mod.loads(f"""
scenes = ["{elsewhere / "..cornell.usda"}", "../../../../etc/passwd", "$(touch {tmp_path}/pwned)"]
backends = ["embree"]
methods = ["restir"]
seeds = [0]
frames = 1
resolution = [16, 12]
[reference]
spp = 4
""")
    before = files_under(tmp_path)
    summary = run_batch(spec, out / "s.sqlite", out, progress=False)
    after = files_under(tmp_path)
    written = after - before
    assert written and all(out in p.parents for p in written), sorted(
        map(str, written - {p for p in written if out in p.parents})
    )
    assert not (tmp_path / "pwned").exists()
    assert summary.counts["ok"] == 2  # the copied scene ran, reference + restir
    assert sum("etc/passwd" in p for p in summary.problems) == 1 and sum("pwned" in p for p in summary.problems) == 1
