"""The real-world-style bundled scene (scenes/usd/shader_ball.usda): loads with its approximations listed, plans, and
is rewritten identically by its authoring script."""

import numpy as np
import pytest

from pipeline.plan import make_plan
from pipeline.scene_check import check_scene
from pipeline.usd.loader import load_scene
from scenes import author_wild

SHADER_BALL = author_wild.OUT / "shader_ball.usda"


def test_shader_ball_loads_textured_subsets_and_face_colours():
    scene = load_scene(SHADER_BALL)
    by_path = {m.path: m for m in scene.meshes}
    assert set(by_path) == {"/World/Ball/Upper", "/World/Ball", "/World/Pedestal", "/World/Floor"}
    upper = by_path["/World/Ball/Upper"]
    assert upper.albedo_texture == 0 and upper.uvs.shape == (len(upper.indices), 3, 2)
    (tex,) = scene.textures
    assert tex.pixels.shape == (16, 16, 3) and tex.path.endswith("checker.png")
    srgb = np.array([230, 120, 40]) / 255.0
    assert tex.pixels[0, 0] == pytest.approx(((srgb + 0.055) / 1.055) ** 2.4, abs=1e-5)
    assert by_path["/World/Ball"].albedo == pytest.approx([0.63, 0.065, 0.05])
    pedestal = by_path["/World/Pedestal"]
    assert pedestal.corner_albedo.shape == (len(pedestal.indices), 3, 3)
    # uniform displayColor: the three corners of a triangle share their face's colour
    assert np.all(pedestal.corner_albedo == pedestal.corner_albedo[:, :1])
    kinds = {a["kind"]: a for a in scene.approximations}
    assert set(kinds) == {"non-planar polygons"} and kinds["non-planar polygons"]["count"] == 48
    plan = make_plan(scene)
    assert "colour_leak" in plan.names("metrics")
    assert "non-planar polygons" in plan.format()


def test_shader_ball_round_trips_through_the_interchange():
    check_scene(SHADER_BALL)


def test_author_wild_rewrites_the_same_scene(tmp_path, monkeypatch):
    monkeypatch.setattr(author_wild, "OUT", tmp_path)
    author_wild.main(["shader_ball"])
    assert (tmp_path / "shader_ball.usda").read_bytes() == SHADER_BALL.read_bytes()
    checker = author_wild.CHECKER
    assert (tmp_path / checker).read_bytes() == (SHADER_BALL.parent / checker).read_bytes()
