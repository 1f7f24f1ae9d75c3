"""Fixtures shared by the test files: one session-wide cache of renders (and of the interchange
folders the native binaries read), so a render several tests need is made once per session."""

from __future__ import annotations

from collections.abc import Callable, Hashable
from pathlib import Path
from typing import Any

import pytest

from core import interchange
from pipeline.scenes_index import resolve
from pipeline.usd.loader import load_scene


class RenderCache:
    """key -> what make(out_folder) returned the first time the key was asked for. A key names
    everything the render depends on (who renders it, scene, method, seed, frames, spp, ...)."""

    def __init__(self, root: Path):
        self.root = root
        self._made: dict[Hashable, Any] = {}

    def get(self, key: Hashable, make: Callable[[Path], Any]) -> Any:
        if key not in self._made:
            self._made[key] = make(self.root / f"r{len(self._made)}")
        return self._made[key]


@pytest.fixture(scope="session")
def render_cache(tmp_path_factory) -> RenderCache:
    return RenderCache(tmp_path_factory.mktemp("renders"))


@pytest.fixture(scope="session")
def interchange_folder(render_cache) -> Callable[..., Path]:
    """(bundled scene name, (width, height)) -> a folder with its interchange, written once."""

    def get(name: str, res: tuple[int, int]) -> Path:
        def write(folder: Path) -> Path:
            interchange.write(load_scene(resolve(name), resolution=res), folder)
            return folder

        return render_cache.get(("interchange", name, tuple(res)), write)

    return get
