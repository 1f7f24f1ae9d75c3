"""The effect plan's rules, on bundled scenes and small stages."""

import pytest
from pxr import Gf, UsdLux, Vt
from usd_builders import bind_preview_surface, minimal_stage, save

from core.features import features
from core.ir import SceneError
from pipeline.plan import make_plan
from pipeline.scenes_index import resolve
from pipeline.usd.loader import load_scene


def skipped(plan):
    return {(s.kind, s.name): s.reason for s in plan.skipped}


def test_static_monochrome_scene():
    plan = make_plan(load_scene(resolve("cornell")))
    assert plan.names("passes") == ["primary_hits", "direct_lighting"]
    assert plan.names("methods") == ["restir", "bitterli2020", "wyman2021", "tokuyoshi2024", "reference"]
    assert set(plan.names("metrics")) == {"rmspe", "bias_variance", "flip", "time", "rays_per_pixel"}
    why = skipped(plan)
    assert why["pass", "motion_vectors"].startswith("static")
    assert why["metric", "temporal_delay"].startswith("static")
    assert why["metric", "colour_leak"] == "all lights share one chromaticity: no colour leak to measure"
    assert why["method", "tokuyoshi2024-rgb"] == why["metric", "colour_leak"]
    assert why["pass", "instant_radiosity"]


def test_coloured_lights_add_colour_leak():
    plan = make_plan(load_scene(resolve("colour_leak")))
    assert "colour_leak" in plan.names("metrics")
    assert {"tokuyoshi2024+bitterli2020", "tokuyoshi2024-rgb"} <= set(plan.names("methods"))


def test_animation_adds_motion_and_temporal_delay():
    scene = load_scene(resolve("moving_occluder"))
    plan = make_plan(scene)
    assert "motion_vectors" in plan.names("passes")
    assert "temporal_delay" in plan.names("metrics")
    assert {"animation", "camera_motion", "rect"} <= features(scene)


def test_vpl_request_adds_instant_radiosity():
    scene = load_scene(resolve("vpl_room"))
    assert "instant_radiosity" in make_plan(scene).names("passes")
    assert features(scene) == {"disk", "vpl"}


def test_vpls_off_a_coloured_wall_add_colour_leak(tmp_path):
    """A white light and a red floor: no colour leak in direct light, but with instant radiosity
    the VPLs on the floor are red beside the white light (the talk's colour-leak case)."""
    stage = minimal_stage(tmp_path / "s.usda")
    bind_preview_surface(stage, "/World/Floor", diffuse=(0.7, 0.1, 0.1))
    assert "colour_leak" not in make_plan(load_scene(save(stage))).names("metrics")
    stage.GetRootLayer().customLayerData = {"visreuse": {"vpl": {"count": 16, "clamp": 10.0}}}
    plan = make_plan(load_scene(save(stage)))
    assert "colour_leak" in plan.names("metrics")
    (reason,) = [i.reason for i in plan.metrics if i.name == "colour_leak"]
    assert "via /World/Floor" in reason
    assert "colour_leak" in make_plan(load_scene(resolve("vpl_room"))).names("metrics")  # red and green walls


def test_emissive_mesh_chromaticity_counts(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda")
    bind_preview_surface(stage, "/World/Floor", emissive=(1.0, 0.2, 0.2))
    scene = load_scene(save(stage))
    assert "emissive_mesh" in features(scene)
    plan = make_plan(scene)
    assert "colour_leak" in plan.names("metrics")
    assert plan.summary["emissive_meshes"] == 1 and plan.summary["lights"] == 1


def test_zero_power_light_has_no_chromaticity(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda")
    red = UsdLux.SphereLight.Define(stage, "/World/Red")
    red.GetColorAttr().Set(Gf.Vec3f(1, 0, 0))
    red.GetIntensityAttr().Set(0.0)
    assert "colour_leak" not in make_plan(load_scene(save(stage))).names("metrics")


def test_chromaticity_threshold(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda")
    near = UsdLux.SphereLight.Define(stage, "/World/Near")
    near.GetColorAttr().Set(Gf.Vec3f(1.03, 1.0, 1.0))  # rg distance ~0.01
    assert "colour_leak" not in make_plan(load_scene(save(stage))).names("metrics")
    near.GetColorAttr().Set(Gf.Vec3f(1.2, 1.0, 1.0))  # ~0.05
    assert "colour_leak" in make_plan(load_scene(save(stage))).names("metrics")


def test_declaration_restricts(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda")
    stage.GetRootLayer().customLayerData = {
        "visreuse": {
            "methods": Vt.StringArray(["restir", "reference"]),
            "metrics": Vt.StringArray(["rmspe", "time"]),
            "skip": {"time": "timed elsewhere"},
        }
    }
    plan = make_plan(load_scene(save(stage)))
    assert plan.names("methods") == ["restir", "reference"]
    assert plan.names("metrics") == ["rmspe"]
    why = skipped(plan)
    assert why["method", "wyman2021"] == "not declared by the scene"
    assert why["metric", "time"] == "skipped by the scene: timed elsewhere"


@pytest.mark.parametrize(
    "declared, attribute",
    [
        ({"methods": Vt.StringArray(["nope"])}, "customLayerData.visreuse.methods"),
        ({"metrics": Vt.StringArray(["nope"])}, "customLayerData.visreuse.metrics"),
        ({"skip": {"nope": "x"}}, "customLayerData.visreuse.skip"),
    ],
)
def test_bad_declaration(tmp_path, declared, attribute):
    stage = minimal_stage(tmp_path / "s.usda")
    stage.GetRootLayer().customLayerData = {"visreuse": declared}
    with pytest.raises(SceneError, match=attribute.replace(".", r"\.")):
        make_plan(load_scene(save(stage)))


def test_plan_serialises_and_formats():
    plan = make_plan(load_scene(resolve("petit_coin")))
    d = plan.to_dict()
    assert d["summary"]["lights"] == 40 and set(d) >= {"passes", "methods", "metrics", "skipped"}
    text = plan.format()
    assert "40 light(s)" in text and "skipped:" in text
    import json

    json.dumps(d)


def test_spatially_varying_albedo_is_a_feature_backends_must_declare():
    """The shader ball's texture and per-face colours: a backend that cannot sample them skips
    the scene with a reason instead of rendering it in its constant albedo."""
    from renderers.registry import renderers

    assert "varying_albedo" in features(load_scene(resolve("shader_ball")))
    assert "varying_albedo" not in features(load_scene(resolve("cornell")))
    assert all("varying_albedo" in r.features for r in renderers().values())
