"""docs/plugins.md's minimal example is run as written: it is a valid plugin (the interface's
checks refuse a bad job before rendering) and it passes the shared resampling vectors."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from core.params import ParameterError
from renderers.base import Job, Renderer, RenderError

ROOT = Path(__file__).resolve().parents[1]


def _example() -> dict:
    text = (ROOT / "docs" / "plugins.md").read_text()
    block = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    namespace: dict = {}
    exec(compile(block, "docs/plugins.md", "exec"), namespace)  # noqa: S102 - the doc's own code
    return namespace


def test_the_minimal_example_passes_the_shared_vectors():
    n = _example()["check_vectors"](ROOT / "tests" / "vectors" / "resampling.json")
    assert n > 10


def test_the_minimal_example_is_a_plugin_the_batch_can_ask():
    plugin = _example()["MinimalRenderer"]()
    assert isinstance(plugin, Renderer) and plugin.availability() == (True, "")
    with pytest.raises(ParameterError, match="unknown method"):
        plugin.checked_params(Job(scene="x.usda", backend="minimal", method="nope", out="/tmp/x"))
    with pytest.raises(RenderError, match="renders nothing"):
        plugin.render(Job(scene="x.usda", backend="minimal", method="restir", out="/tmp/x", resolution=(8, 8)))
