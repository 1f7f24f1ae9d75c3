"""--strict on `visreuse render` and `visreuse run`, and the approximation record in render.json
and the batch's scene information (what the plan and the report show)."""

import json

from command_line import run_command
from pxr import UsdGeom
from usd_builders import minimal_stage, save

from pipeline.batch.scenes import load_scene_info


def _approximated_stage(tmp_path) -> str:
    stage = minimal_stage(tmp_path / "ball.usda", resolution=(8, 6))
    UsdGeom.Sphere.Define(stage, "/World/Ball").GetRadiusAttr().Set(0.3)
    return save(stage)


def test_render_strict_refuses_before_rendering(tmp_path, capsys):
    path = _approximated_stage(tmp_path)
    out = tmp_path / "out"
    assert (
        run_command(
            "render", path, "--backend", "mitsuba", "--method", "restir", "--out", out, "--frames", "1", "--strict"
        )
        == 2  # bad input: the scene is refused, nothing is rendered
    )
    err = capsys.readouterr().err
    assert "/World/Ball" in err and "refused by --strict" in err
    assert not (out / "render.json").exists()


def test_render_records_approximations_in_render_json(tmp_path):
    path = _approximated_stage(tmp_path)
    out = tmp_path / "out"
    assert run_command("render", path, "--backend", "mitsuba", "--method", "restir", "--out", out, "--frames", "1") == 0
    record = json.loads((out / "render.json").read_text())
    (entry,) = record["approximations"]
    assert entry["kind"] == "implicit surface tessellated" and entry["prims"] == ["/World/Ball"]


def test_batch_scene_info_carries_the_plan_with_approximations(tmp_path):
    info = load_scene_info(_approximated_stage(tmp_path))
    assert info.plan["approximations"][0]["kind"] == "implicit surface tessellated"
    assert "approximated: implicit surface tessellated x1 (/World/Ball)" in info.plan_text


def test_run_strict_refuses_the_scene(tmp_path, capsys):
    path = _approximated_stage(tmp_path)
    spec = tmp_path / "spec.toml"
    spec.write_text(
        f'scenes = ["{path}"]\nbackends = ["mitsuba"]\nmethods = ["restir"]\n'
        "seeds = [0]\nframes = 1\nresolution = [8, 6]\n[reference]\nspp = 4\nseed = 1\n"
    )
    code = run_command(
        "run", spec, "--store", tmp_path / "s.sqlite", "--out", tmp_path / "res", "--no-progress", "--strict"
    )
    err = capsys.readouterr().err
    assert code == 1 and "refused by --strict" in err and "/World/Ball" in err


def test_report_scene_section_lists_the_approximations(tmp_path):
    from types import SimpleNamespace

    from reports.sections.scene import _plan

    info = load_scene_info(_approximated_stage(tmp_path))
    shown = _plan(SimpleNamespace(plan=info.plan, plan_text=info.plan_text))
    (line,) = shown["approximations"]
    assert line.startswith("approximated: implicit surface tessellated x1 (/World/Ball)")
