"""`scenes check` never raises: on every bundled scene and on every stage the bad-input suite
authors (broken ones, approximated ones, shaped lights), it prints ok or one FAIL line that
names the prim, and exits 0 or 1."""

from __future__ import annotations

from pathlib import Path

import pytest
import test_bad_input_usd as bad
from command_line import run_command
from pxr import Gf, UsdLux
from usd_builders import minimal_stage, save

BUNDLED = sorted((Path(__file__).resolve().parent.parent / "scenes" / "usd").glob("*.usda"))


def shaped_lights(stage):
    """Every light type that takes ShapingAPI, shaped (the stage that crashed `scenes check`)."""
    for i, kind in enumerate((UsdLux.SphereLight, UsdLux.RectLight, UsdLux.DiskLight)):
        light = kind.Define(stage, f"/World/Spot{i}")
        light.AddTranslateOp().Set(Gf.Vec3d(0.3 * i, 1.5, 0))
        light.AddRotateXOp().Set(-90.0)
        api = UsdLux.ShapingAPI.Apply(light.GetPrim())
        api.CreateShapingConeAngleAttr(35.0)
        api.CreateShapingFocusTintAttr(Gf.Vec3f(0.2, 0.1, 0.0))
    return "/World/Spot0", ""


@pytest.mark.parametrize("scene", BUNDLED, ids=lambda p: p.stem)
def test_scenes_check_passes_every_bundled_scene(scene, capsys):
    assert run_command("scenes", "check", scene) == 0
    assert capsys.readouterr().out.startswith(f"ok   {scene}")


MUTATIONS = [shaped_lights, *bad.CASES, *bad.APPROXIMATED]


@pytest.mark.parametrize("mutate", MUTATIONS, ids=lambda f: f.__name__)
def test_scenes_check_answers_every_authored_stage_in_one_line(tmp_path, mutate, capsys):
    stage = minimal_stage(tmp_path / f"{mutate.__name__}.usda")
    prim, _ = mutate(stage)
    path = save(stage)
    for strict in ((), ("--strict",)):
        status = run_command("scenes", "check", path, *strict)
        out = capsys.readouterr().out
        assert status in (0, 1), out
        if status == 1:
            fails = [line for line in out.splitlines() if line.startswith("FAIL")]
            assert len(fails) == 1 and prim in fails[0] and "internal error" not in fails[0], out
