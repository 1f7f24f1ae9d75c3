"""The bundled scenes, their authoring script, and the scenes / plan / backends commands."""

import importlib.util
import json

import numpy as np
import pytest

from pipeline import cli
from pipeline.scenes_index import SCENES_DIR, bundled, resolve
from pipeline.usd.loader import load_scene, resolution_source

EXPECTED = {
    "cornell",
    "colour_leak",
    "petit_coin",
    "moving_occluder",
    "many_lights",
    "vpl_room",
    "hard_cases",
    "sky_and_sun",
    "shader_ball",
}


@pytest.fixture
def run_cli(monkeypatch, capsys):
    """pipeline.cli.main with the commands whose modules exist (render.py is another engineer's)."""
    present = [c for c in cli.COMMANDS if importlib.util.find_spec(f"pipeline.commands.{c}")]
    monkeypatch.setattr(cli, "COMMANDS", present)

    def run(*argv):
        code = cli.main(list(argv))
        out = capsys.readouterr()
        return code, out.out + out.err

    return run


def test_bundled_set_and_sizes():
    assert {p.stem for p in bundled()} == EXPECTED
    for path in bundled():
        assert path.stat().st_size < 2 * 1024 * 1024, path


@pytest.mark.parametrize("path", bundled(), ids=lambda p: p.stem)
def test_bundled_scene_loads(path):
    scene = load_scene(path)
    assert resolution_source(path) == "/Render/Settings"
    w, h = scene.resolution
    assert w * h <= 192 * 120
    assert scene.declared.get("purpose")
    assert scene.lights or scene.emissive_meshes
    # apertures authored to match the image aspect
    from pxr import Usd, UsdGeom

    stage = Usd.Stage.Open(str(path))  # keep the stage alive while its prims are used
    cam = UsdGeom.Camera(stage.GetPrimAtPath(scene.camera.path))
    assert cam.GetHorizontalApertureAttr().Get() / cam.GetVerticalApertureAttr().Get() == pytest.approx(w / h, rel=1e-5)


def test_scene_contents():
    assert load_scene(resolve("moving_occluder")).frames == 16
    many = load_scene(resolve("many_lights"))
    assert len(many.lights) + sum(len(m.indices) for m in many.emissive_meshes) >= 4000
    assert len(load_scene(resolve("petit_coin")).lights) == 40
    vpl = load_scene(resolve("vpl_room")).vpl
    assert (vpl.count, vpl.clamp) == (256, 10.0)
    hard = {l.path: l for l in load_scene(resolve("hard_cases")).lights}
    assert hard["/World/Lights/tiny_bright"].radius == pytest.approx(1e-4)
    assert not np.any(hard["/World/Lights/off"].radiance)


def test_author_rewrites_the_same_scenes(tmp_path, monkeypatch):
    import scenes.author as author

    monkeypatch.setattr(author, "OUT", tmp_path)
    author.main(["cornell", "hard_cases", "sky_and_sun"])
    for name in ("cornell", "hard_cases", "sky_and_sun"):
        assert (tmp_path / f"{name}.usda").read_text() == (SCENES_DIR / f"{name}.usda").read_text()
    # the dome's texture too, byte for byte: a re-authored checkout shows no changed file
    assert (tmp_path / "sky_and_sun.sky.exr").read_bytes() == (SCENES_DIR / "sky_and_sun.sky.exr").read_bytes()


def test_resolve(tmp_path):
    assert resolve("cornell") == SCENES_DIR / "cornell.usda"
    assert resolve(str(SCENES_DIR / "cornell.usda")) == SCENES_DIR / "cornell.usda"
    with pytest.raises(FileNotFoundError, match="bundled"):
        resolve("nope")


def test_cli_scenes_list(run_cli):
    code, out = run_cli("scenes", "list")
    assert code == 0
    for name in EXPECTED:
        assert name in out
    assert "160x120" in out


def test_cli_scenes_check_continues_after_failure(run_cli, tmp_path):
    bad = tmp_path / "bad.usda"
    bad.write_text("#usda 1.0\n(\n")
    code, out = run_cli("scenes", "check", str(bad), "cornell", "nope")
    assert code == 1
    assert f"FAIL {bad}" in out and "ok   cornell" in out and "FAIL nope" in out


def test_cli_scenes_check_ok(run_cli):
    code, out = run_cli("scenes", "check", "cornell", "colour_leak")
    assert code == 0 and out.count("ok ") == 2


def test_cli_plan(run_cli):
    code, out = run_cli("plan", "moving_occluder")
    assert code == 0 and "motion_vectors" in out and "temporal_delay" in out
    code, out = run_cli("plan", "cornell", "--json")
    assert code == 0 and json.loads(out)["summary"]["lights"] == 1
    code, out = run_cli("plan", "nope")
    assert code == 2 and "nope" in out  # bad input: README's exit code 2, the name said


def test_cli_backends(run_cli, monkeypatch):
    import renderers.registry as registry
    from renderers.base import Renderer

    class Good(Renderer):
        name, methods = "good", ("restir",)

        def version(self):
            return "1.0"

        def availability(self):
            return True, ""

    monkeypatch.setattr(registry, "load_all", lambda: {"broken": ImportError("no module named x"), "good": Good()})
    code, out = run_cli("backends", "--json")
    rows = {r["name"]: r for r in json.loads(out)}
    assert code == 0
    assert rows["good"]["available"] and rows["good"]["methods"] == ["restir"]
    assert not rows["broken"]["available"] and "no module named x" in rows["broken"]["reason"]
    code, out = run_cli("backends")
    assert "broken" in out and "unavailable" in out


@pytest.mark.parametrize(
    "argv", [["scenes", "--help"], ["scenes", "check", "--help"], ["plan", "--help"], ["backends", "--help"]]
)
def test_help(run_cli, argv):
    with pytest.raises(SystemExit) as info:
        run_cli(*argv)
    assert info.value.code == 0
