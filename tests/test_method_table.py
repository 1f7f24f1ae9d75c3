"""The method table (core/method_table.json) is the one definition of the methods and
their parameters: Python validates with it, and each native binary, which compiles it in,
resolves every method's switches and every parameter's default and bounds to the same values
(render.json's "resolved"), and refuses a bad value with the same message."""

from __future__ import annotations

import json
import re
import subprocess

import pytest
from render_helpers import require

from core import interchange
from core.method_table import methods, parameters, table
from core.params import ParameterError, parse_sets
from pipeline.scenes_index import resolve
from pipeline.usd.loader import load_scene

NATIVE = ("embree", "vulkan")
# A non-default value of every parameter, to see each one reach its field.
OTHER_VALUES = {
    "m_init": "5",
    "m_cap": "7",
    "spatial_k": "3",
    "spatial_radius": "9.5",
    "mis": "pairwise",
    "rays": "age",
    "spatial_fraction": "0.25",
    "max_age": "2",
    "max_distance": "3.5",
    "temporal": "0",
    "normal_threshold": "0.75",
    "depth_threshold": "0.25",
    "target": "luminance",
}


def test_every_parameter_has_a_valid_default_and_a_value_above():
    assert set(OTHER_VALUES) == set(parameters())
    for key, p in parameters().items():
        assert p.valid(p.default), key
        assert parse_sets({key: OTHER_VALUES[key]})[key] == p.parse(OTHER_VALUES[key])


def test_the_words_of_each_bound_match_the_bound():
    """`what` is written in the table for the messages of both languages; it must say the bounds."""
    for key, p in parameters().items():
        if p.type == "enum":
            assert all(v in p.what for v in p.values), key
            continue
        if p.min is not None and p.type == "int" and p.max is not None and p.max < 1e6 and p.max - p.min > 1:
            assert f"[{int(p.min)}, {int(p.max)}]" in p.what, key
        if p.min_exclusive:
            assert f"> {p.min:g}" in p.what, key
            with pytest.raises(ParameterError, match="expected " + re.escape(p.what)):
                parse_sets({key: str(p.min)})


def test_a_method_row_with_an_impossible_switch_is_refused(tmp_path, monkeypatch):
    from core import method_table

    bad = table() | {"methods": [dict(table()["methods"][0], id="broken", carry_rgb=True)]}
    path = tmp_path / "t.json"
    path.write_text(json.dumps(bad))
    monkeypatch.setattr(method_table, "TABLE_PATH", path)
    method_table.table.cache_clear()
    try:
        with pytest.raises(ValueError, match="broken.*carry_rgb needs combine = wis"):
            method_table.table()
    finally:
        method_table.table.cache_clear()


@pytest.fixture(scope="module")
def tiny_scene(tmp_path_factory):
    folder = tmp_path_factory.mktemp("scene")
    interchange.write(load_scene(resolve("cornell"), resolution=(8, 6)), folder)
    return folder


def _run(backend: str, scene, out, method: str, sets: dict) -> subprocess.CompletedProcess:
    cmd = [
        str(require(backend).binary()),
        "--scene",
        str(scene),
        "--method",
        method,
        "--out",
        str(out),
        "--spp",
        "1",
        "--frames",
        "1",
    ]
    for k, v in sets.items():
        cmd += ["--set", f"{k}={v}"]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120)


def _switches(m) -> dict:
    return {name: getattr(m, name) for name in table()["switches"]}


@pytest.mark.parametrize("backend", NATIVE)
def test_native_binaries_resolve_every_method_as_the_table_says(backend, tiny_scene, tmp_path):
    defaults = {k: p.default for k, p in parameters().items()}
    for m in methods().values():
        p = _run(backend, tiny_scene, tmp_path / m.id, m.id, {})
        assert p.returncode == 0, p.stderr
        resolved = json.loads((tmp_path / m.id / "render.json").read_text())["resolved"]
        assert resolved["switches"] == _switches(m), m.id
        assert resolved["parameters"] == pytest.approx(defaults), m.id
    p = _run(backend, tiny_scene, tmp_path / "set", "tokuyoshi2024", OTHER_VALUES)
    assert p.returncode == 0, p.stderr
    resolved = json.loads((tmp_path / "set" / "render.json").read_text())["resolved"]["parameters"]
    assert resolved == pytest.approx(parse_sets(OTHER_VALUES))


@pytest.mark.parametrize("backend", NATIVE)
@pytest.mark.parametrize(
    "key, value",
    [
        ("m_init", "0"),
        ("m_init", "257"),
        ("spatial_radius", "0"),
        ("mis", "heuristic"),
        ("temporal", "2"),
        ("spatial_fraction", "1.5"),
        ("normal_threshold", "nan"),
        ("max_age", "2.5"),
        ("target", "rgb"),
    ],
)
def test_native_binaries_refuse_a_bad_value_in_the_words_python_uses(backend, key, value, tiny_scene, tmp_path):
    with pytest.raises(ParameterError) as python:
        parse_sets({key: value})
    p = _run(backend, tiny_scene, tmp_path / "bad", "restir", {key: value})
    assert p.returncode != 0
    assert str(python.value).replace("'", "") in p.stderr.replace("'", "")
