"""UsdLux light linking honoured exactly (core/light_links.py): a light linked to one of two
quads lights that quad only, on every backend, in the reference and in the ReSTIR methods, and
the plan and the interchange carry the link."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Gf, UsdGeom, UsdLux
from render_helpers import render_stage
from usd_builders import minimal_stage, save

from core import interchange
from core.emitters import FIELDS, emitter_records
from pipeline.camera_rays import primary_ray
from pipeline.usd.loader import load_scene

RES = (20, 10)


def _quad(stage, path, x0, x1):
    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.GetPointsAttr().Set([(x0, 0, 1), (x1, 0, 1), (x1, 0, -1), (x0, 0, -1)])
    mesh.GetFaceVertexCountsAttr().Set([4])
    mesh.GetFaceVertexIndicesAttr().Set([0, 1, 2, 3])
    mesh.GetSubdivisionSchemeAttr().Set("none")


def linked_stage(tmp_path) -> str:
    """Quads A (x < 0) and B (x > 0) seen from above; a point light linked to A, a dim rect
    light (unlinked) over both."""
    stage = minimal_stage(tmp_path / "linked.usda", resolution=RES)
    stage.RemovePrim("/World/Floor")
    _quad(stage, "/World/A", -2.0, 0.0)
    _quad(stage, "/World/B", 0.0, 2.0)
    cam = UsdGeom.Camera(stage.GetPrimAtPath("/World/Cam"))
    cam.GetHorizontalApertureAttr().Set(40.0)
    cam.GetVerticalApertureAttr().Set(20.0)
    xf = UsdGeom.Xformable(cam)
    xf.ClearXformOpOrder()
    xf.AddTranslateOp().Set(Gf.Vec3d(0, 2.0, 0))
    xf.AddRotateXOp().Set(-90.0)
    UsdLux.RectLight(stage.GetPrimAtPath("/World/Light")).GetIntensityAttr().Set(0.2)
    key = UsdLux.SphereLight.Define(stage, "/World/Key")
    key.CreateRadiusAttr(0.0)
    key.CreateIntensityAttr(3.0)
    key.AddTranslateOp().Set(Gf.Vec3d(0.0, 1.0, 0.0))
    link = UsdLux.LightAPI(key).GetLightLinkCollectionAPI()
    link.GetIncludeRootAttr().Set(False)
    link.GetIncludesRel().AddTarget("/World/A")
    return save(stage)


def test_the_link_reaches_the_ir_the_records_and_the_interchange(tmp_path):
    scene = load_scene(linked_stage(tmp_path))
    key = next(l for l in scene.lights if l.path == "/World/Key")
    rect = next(l for l in scene.lights if l.path == "/World/Light")
    assert key.light_link == ["/World/A"] and rect.light_link is None
    assert not {"light linking"} & {a["kind"] for a in scene.approximations}
    records = emitter_records(scene, 0)
    groups = {int(r[FIELDS["source"]]): int(r[FIELDS["link_group"]]) for r in records}
    assert groups[scene.lights.index(key)] == 1 and groups[scene.lights.index(rect)] == 0
    interchange.write(scene, tmp_path / "ic")
    header = interchange.read_header(tmp_path / "ic")
    assert {m["path"]: m["light_links"] for m in header["meshes"]} == {"/World/A": 1, "/World/B": 0}
    assert interchange.read(tmp_path / "ic").lights[scene.lights.index(key)].light_link == ["/World/A"]


def _key_only(scene) -> np.ndarray:
    """The point light's share at each pixel: albedo / pi * I cos / d^2 on A, 0 on B."""
    out = np.zeros((RES[1], RES[0]))
    for py in range(RES[1]):
        for px in range(RES[0]):
            o, d = primary_ray(scene, 0, px, py)
            x = o + (-o[1] / d[1]) * d
            if -2 < x[0] < 0 and abs(x[2]) < 1:
                w = np.array([0.0, 1.0, 0.0]) - x
                dist = np.linalg.norm(w)
                out[py, px] = 0.18 / np.pi * 3.0 * (w[1] / dist) / dist**2
    return out


def _render(path, backend, method, out, spp=1, frames=1):
    return render_stage(backend, path, out, method, frames=frames, spp=spp, seed=3)[-1]


@pytest.mark.parametrize("backend", ["embree", "vulkan", "mitsuba"])
def test_a_linked_light_lights_only_its_linked_mesh_on_every_backend(tmp_path, backend):
    """The reference with the key light alone unlinked vs linked: the difference is the key's
    share on A (closed form, noise-free: a point light) and nothing on B."""
    path = linked_stage(tmp_path)
    scene = load_scene(path)
    img = _render(path, backend, "reference", tmp_path / backend, spp=64)
    lum = img.rgb.astype(np.float64)[..., 1]
    var = img.var[..., 1].astype(np.float64)
    key = _key_only(scene)
    on_a, on_b = key > 0, np.zeros_like(key, bool)
    for py in range(RES[1]):
        for px in range(RES[0]):
            o, d = primary_ray(scene, 0, px, py)
            x = o + (-o[1] / d[1]) * d
            on_b[py, px] = 0 < x[0] < 2 and abs(x[2]) < 1
    assert on_a.sum() > 20 and on_b.sum() > 20
    # the rect light (unlinked) lights both quads the same away from the middle: compare A - key
    # with B mirrored, within 5 standard errors of the means
    rest_a = (lum - key)[on_a].mean()
    rest_b = lum[on_b].mean()
    se = np.sqrt(var[on_a].mean() / on_a.sum() + var[on_b].mean() / on_b.sum())
    assert abs(rest_a - rest_b) < 5 * se + 1e-4, (rest_a, rest_b, se)
    assert lum[on_a].mean() > 3 * lum[on_b].mean()  # the key's light is on A only


@pytest.mark.parametrize("backend", ["embree", "vulkan", "mitsuba"])
def test_restir_candidates_of_a_linked_light_are_empty_off_its_mesh(tmp_path, backend):
    """With only the linked light, restir's image is 0 on B at every frame (its candidates there
    have p_hat = 0) and positive on A."""
    path = linked_stage(tmp_path)
    from pxr import Usd

    stage = Usd.Stage.Open(path)
    stage.RemovePrim("/World/Light")
    stage.GetRootLayer().Save()
    scene = load_scene(path)
    key = _key_only(scene)
    img = _render(path, backend, "restir", tmp_path / backend, frames=2)
    lum = img.rgb.astype(np.float64)[..., 1]
    assert np.all(lum[key == 0] == 0) and np.all(lum[key > 0] > 0)
    np.testing.assert_allclose(lum[key > 0], key[key > 0], rtol=2e-3)  # one point light: exact
