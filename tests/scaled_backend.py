"""A renderer plugin for tests, installed the way any plugin is: an entry point of the
`visreuse.renderers` group (renderers/registry.py), here from a distribution's metadata folder
put on sys.path (`register`). It is the Embree binary under another backend name whose frames
come out VISREUSE_TEST_SCALE times brighter (variance times its square): a backend regression
planted between two nights, with a version that says the factor, so the night after a change
renders again as a rebuilt backend would."""

from __future__ import annotations

import os
from pathlib import Path

from core.exr import read_exr, write_exr
from renderers.embree.plugin import EmbreeRenderer

NAME = "scaled"
FACTOR = "VISREUSE_TEST_SCALE"


def factor() -> float:
    return float(os.environ.get(FACTOR, "1"))


class ScaledEmbree(EmbreeRenderer):
    name = NAME

    def version(self) -> str:
        return f"{super().version()} x{factor():g}"

    def render_many(self, jobs, raw_ray_baseline: bool = False):
        k = factor()
        for job, result in super().render_many(jobs, raw_ray_baseline):
            if k != 1 and not isinstance(result, Exception):
                for f in result.frames:  # before the batch records the job: its files are final
                    fr = read_exr(f)
                    write_exr(f, fr.rgb * k, None if fr.var is None else fr.var * k * k, fr.aux, fr.attributes)
            yield job, result


def register(folder: Path, monkeypatch) -> None:
    """Make `scaled` an installed backend in this process and the batch workers it spawns (they
    start with its sys.path): a dist-info folder whose entry_points.txt names the class."""
    info = folder / "visreuse_test_scaled-0.dist-info"
    info.mkdir(parents=True, exist_ok=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: visreuse-test-scaled\nVersion: 0\n")
    (info / "entry_points.txt").write_text(f"[visreuse.renderers]\n{NAME} = {__name__}:ScaledEmbree\n")
    monkeypatch.syspath_prepend(str(folder))
