"""Assets as they arrive: PointInstancers, skinned meshes, references, payloads, variants, .usdz
packages, and `visreuse scenes shot` / `scenes check --strict` on them."""

import math
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest
from command_line import run_command
from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdShade, UsdSkel, UsdUtils, Vt
from usd_builders import bind_preview_surface, minimal_stage, save

from core.instances import instance_meshes
from pipeline.usd.loader import load_scene


def _world_triangles(meshes) -> np.ndarray:
    """Every triangle in world space at frame 0, sorted (order-free comparison)."""
    tris = []
    for m in meshes:
        p = m.positions.astype(np.float64) @ m.to_world[0][:3, :3].T + m.to_world[0][:3, 3]
        tris.append(p[m.indices.astype(np.int64)].reshape(-1, 9))
    out = np.round(np.concatenate(tris), 5)
    return out[np.lexsort(out.T[::-1])]


def _leaf(stage, path):
    leaf = UsdGeom.Mesh.Define(stage, path)
    leaf.GetPointsAttr().Set([(0, 0, 0), (0.2, 0, 0), (0.2, 0.1, 0), (0, 0.1, 0.05)])
    leaf.GetFaceVertexCountsAttr().Set([4])
    leaf.GetFaceVertexIndicesAttr().Set([0, 1, 2, 3])
    leaf.GetSubdivisionSchemeAttr().Set("none")
    return leaf


def test_point_instancer_equals_copies_of_its_prototype(tmp_path):
    rng = np.random.default_rng(3)
    n = 6
    positions = rng.uniform(-1, 1, (n, 3))
    # unit quaternions exact in half precision (orientations are quath), so both paths agree
    # to float rounding: 90/120/180-degree turns about axes and diagonals
    exact = [
        (1, 0, 0, 0),
        (0.5, 0.5, 0.5, 0.5),
        (0, 1, 0, 0),
        (0.5, -0.5, 0.5, -0.5),
        (0, 0, 0, 1),
        (0.5, 0.5, -0.5, 0.5),
    ]
    quats = [Gf.Quath(*q) for q in exact]
    scales = rng.uniform(0.5, 2, (n, 3))

    stage = minimal_stage(tmp_path / "pi.usda")
    pi = UsdGeom.PointInstancer.Define(stage, "/World/Scatter")
    proto = UsdGeom.Xform.Define(stage, "/World/Scatter/Protos/Leaf")
    proto.AddTranslateOp().Set(Gf.Vec3d(0.0, 0.3, 0.0))
    _leaf(stage, "/World/Scatter/Protos/Leaf/Geo")
    pi.GetPrototypesRel().SetTargets([proto.GetPath()])
    pi.GetProtoIndicesAttr().Set([0] * n)
    pi.GetPositionsAttr().Set([Gf.Vec3f(*p) for p in positions])
    pi.GetOrientationsAttr().Set(quats)
    pi.GetScalesAttr().Set([Gf.Vec3f(*s) for s in scales])
    pi.CreateInvisibleIdsAttr().Set([2])
    scene = load_scene(save(stage))
    assert not [m for m in scene.meshes if m.path.startswith("/World/Scatter")]  # instanced, not copied
    assert [m.path for m in scene.prototypes] == ["/World/Scatter/Protos/Leaf/Geo"]
    (table,) = scene.instances
    assert table.to_world.shape == (1, n - 1, 4, 4)  # static; the invisible instance is left out
    notes = {a["kind"]: a for a in scene.approximations}
    assert notes["point instancer (instanced)"]["count"] == n - 1 and notes["point instancer (instanced)"]["note"]
    instanced = instance_meshes(scene)

    copies = minimal_stage(tmp_path / "copies.usda")
    src = UsdGeom.Xform.Define(copies, "/Src")
    _leaf(copies, "/Src/Geo")
    copies.GetPrimAtPath("/Src").SetSpecifier(Sdf.SpecifierClass)
    for i in range(n):
        if i == 2:
            continue
        x = UsdGeom.Xform.Define(copies, f"/World/Copy{i}")
        x.AddTranslateOp().Set(Gf.Vec3d(*positions[i]))
        x.AddOrientOp(UsdGeom.XformOp.PrecisionHalf).Set(quats[i])
        x.AddScaleOp().Set(Gf.Vec3f(*scales[i]))
        inner = UsdGeom.Xform.Define(copies, f"/World/Copy{i}/Leaf")
        inner.AddTranslateOp().Set(Gf.Vec3d(0.0, 0.3, 0.0))
        inner.GetPrim().GetReferences().AddInternalReference(src.GetPath())
    copied = [m for m in load_scene(save(copies)).meshes if m.path.startswith("/World/Copy")]
    np.testing.assert_allclose(_world_triangles(instanced), _world_triangles(copied), atol=2e-5)


def _skinned_stage(path, offset=(5.0, 0.0, 0.0)):
    stage = minimal_stage(path)
    root = UsdSkel.Root.Define(stage, "/World/Char")
    root.AddTranslateOp().Set(Gf.Vec3d(*offset))
    skel = UsdSkel.Skeleton.Define(stage, "/World/Char/Skel")
    skel.GetJointsAttr().Set(["a", "a/b"])
    identity, up = Gf.Matrix4d(1), Gf.Matrix4d().SetTranslate(Gf.Vec3d(0, 1, 0))
    skel.GetBindTransformsAttr().Set(Vt.Matrix4dArray([identity, up]))
    skel.GetRestTransformsAttr().Set(Vt.Matrix4dArray([identity, up]))
    anim = UsdSkel.Animation.Define(stage, "/World/Char/Skel/Anim")
    anim.GetJointsAttr().Set(["a", "a/b"])
    anim.GetTranslationsAttr().Set(Vt.Vec3fArray([Gf.Vec3f(0, 0, 0), Gf.Vec3f(0, 1, 0)]))
    half = math.sqrt(0.5)
    anim.GetRotationsAttr().Set(Vt.QuatfArray([Gf.Quatf(1, 0, 0, 0), Gf.Quatf(half, 0, 0, half)]))
    anim.GetScalesAttr().Set(Vt.Vec3hArray([Gf.Vec3h(1, 1, 1)] * 2))
    UsdSkel.BindingAPI.Apply(skel.GetPrim()).CreateAnimationSourceRel().SetTargets([anim.GetPath()])
    mesh = UsdGeom.Mesh.Define(stage, "/World/Char/Arm")
    mesh.GetPointsAttr().Set([(0, 1, 0), (1, 1, 0), (1, 1, 1)])
    mesh.GetFaceVertexCountsAttr().Set([3])
    mesh.GetFaceVertexIndicesAttr().Set([0, 1, 2])
    binding = UsdSkel.BindingAPI.Apply(mesh.GetPrim())
    binding.CreateSkeletonRel().SetTargets([skel.GetPath()])
    binding.CreateJointIndicesPrimvar(True, 1).Set([1])
    binding.CreateJointWeightsPrimvar(True, 1).Set([1.0])
    binding.CreateGeomBindTransformAttr().Set(identity)
    return stage


def test_skinned_mesh_posed_by_usdskel_at_frame_zero(tmp_path):
    scene = load_scene(save(_skinned_stage(tmp_path / "skin.usda")))
    (arm,) = [m for m in scene.meshes if m.path == "/World/Char/Arm"]
    world = arm.positions.astype(np.float64) @ arm.to_world[0][:3, :3].T + arm.to_world[0][:3, 3]
    # joint b rotates 90 degrees about +z about its origin (0, 1, 0): (x, y, z) -> (1 - y, 1 + x, z)
    rest = np.array([(0, 1, 0), (1, 1, 0), (1, 1, 1)], float)
    posed = np.stack([1 - rest[:, 1], 1 + rest[:, 0], rest[:, 2]], 1) + [5, 0, 0]
    np.testing.assert_allclose(world, posed, atol=1e-5)
    # skinning is evaluated exactly (per frame: tests/test_usd_deform.py), so nothing is recorded
    assert not {"skinned mesh", "skinning failed"} & {a["kind"] for a in scene.approximations}


def _asset(path, *, texture=None):
    """An unlit asset without a camera: a textured quad under /Asset (its defaultPrim)."""
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    root = UsdGeom.Xform.Define(stage, "/Asset")
    stage.SetDefaultPrim(root.GetPrim())
    mesh = _leaf(stage, "/Asset/Geo")
    if texture:
        mat = UsdShade.Material.Define(stage, "/Asset/Looks/M")
        surface = UsdShade.Shader.Define(stage, "/Asset/Looks/M/S")
        surface.CreateIdAttr("UsdPreviewSurface")
        tex = UsdShade.Shader.Define(stage, "/Asset/Looks/M/T")
        tex.CreateIdAttr("UsdUVTexture")
        tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(texture)
        surface.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(
            tex.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
        )
        mat.CreateSurfaceOutput().ConnectToSource(surface.ConnectableAPI(), "surface")
        UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(mat)
        UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.vertex).Set(
            [(0, 0), (1, 0), (1, 1), (0, 1)]
        )
    stage.GetRootLayer().Save()
    return str(path)


def test_unlit_asset_refused_then_shot_renders_it(tmp_path, capsys):
    asset = _asset(tmp_path / "asset.usda")
    assert run_command("scenes", "check", asset) == 1
    assert "visreuse scenes shot" in capsys.readouterr().out
    shot = tmp_path / "shots" / "shot.usda"
    assert run_command("scenes", "shot", asset, "--out", shot, "--lights", "rect,distant", "--resolution", "64x48") == 0
    scene = load_scene(shot)
    assert scene.resolution == (64, 48) and scene.camera.path == "/Shot/Camera"
    assert sorted(l.type for l in scene.lights) == ["distant", "rect"]
    (geo,) = scene.meshes
    assert geo.path == "/Asset/Geo"
    # the whole asset is in front of the camera and inside its frustum
    cam = np.linalg.inv(scene.camera.to_world[0])
    p = geo.positions.astype(np.float64) @ geo.to_world[0][:3, :3].T + geo.to_world[0][:3, 3]
    local = p @ cam[:3, :3].T + cam[:3, 3]
    assert np.all(local[:, 2] < 0)
    t = scene.camera.tan_half_fov_y
    assert np.all(np.abs(local[:, 1] / -local[:, 2]) < t)
    assert np.all(np.abs(local[:, 0] / -local[:, 2]) < t * 64 / 48)


def test_shot_of_an_x_up_asset_keeps_x_and_frames_it_upright(tmp_path, capsys):
    """upAxis X (outside UsdGeom's Y | Z, exported by some DCCs; usd-wg's upAxis_X.usda): the
    shot crashed in UsdGeom.SetStageUpAxis. It restates X and frames the asset with the
    camera's up along the stage's +X (+Y once the loader turns X-up to Y-up)."""
    asset = _asset(tmp_path / "asset.usda")
    layer = Sdf.Layer.FindOrOpen(asset)
    layer.pseudoRoot.SetInfo("upAxis", "X")
    layer.Save()
    shot = tmp_path / "shot.usda"
    assert run_command("scenes", "shot", asset, "--out", shot) == 0
    assert Usd.Stage.Open(str(shot)).GetMetadata("upAxis") == "X"
    assert run_command("scenes", "check", shot) == 0
    assert "upAxis X" in capsys.readouterr().out
    scene = load_scene(shot)
    (geo,) = scene.meshes
    cam = np.linalg.inv(scene.camera.to_world[0])
    p = geo.positions.astype(np.float64) @ geo.to_world[0][:3, :3].T + geo.to_world[0][:3, 3]
    local = p @ cam[:3, :3].T + cam[:3, 3]
    assert np.all(local[:, 2] < 0)
    up = scene.camera.to_world[0][:3, 1]
    assert up[1] / np.linalg.norm(up) > 0.9  # the camera's up is the world's +Y: not rolled


def test_shot_frames_the_geometry_not_the_lamp_far_above_it(tmp_path, capsys):
    """OpenUSD's mxLights.usda: two unit spheres and a DiskLight 10 units above them. Framing
    the lights' bounds too left the spheres a few pixels ("camera sees no geometry")."""
    stage = Usd.Stage.CreateNew(str(tmp_path / "asset.usda"))
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    for name, x in (("Left", -1.5), ("Right", 1.5)):
        UsdGeom.Sphere.Define(stage, f"/{name}").AddTranslateOp().Set(Gf.Vec3d(x, 0, 0))
    lamp = UsdLux.DiskLight.Define(stage, "/Lights/Disk")
    lamp.AddTranslateOp().Set(Gf.Vec3d(0, 10, 5))
    stage.GetRootLayer().Save()
    shot = tmp_path / "shot.usda"
    assert run_command("scenes", "shot", tmp_path / "asset.usda", "--out", shot) == 0
    assert "kept the asset's 1 light(s): /Lights/Disk" in capsys.readouterr().out
    assert run_command("scenes", "check", shot) == 0
    assert "camera sees no geometry" not in capsys.readouterr().out
    scene = load_scene(shot)
    cam = np.linalg.inv(scene.camera.to_world[0])
    centre = cam[:3, :3] @ np.array([1.5, 0.0, 0.0]) + cam[:3, 3]
    assert 1 / -centre[2] > 0.1 * scene.camera.tan_half_fov_y  # a sphere spans > 10% of the frame


def test_shot_answers_an_unforeseen_error_in_one_line(tmp_path, monkeypatch, capsys):
    def refuse(*args, **kwargs):
        raise RuntimeError("\n\tError in 'UsdGeomSetStageUpAxis':\n 'not X'")

    monkeypatch.setattr("pipeline.usd.shot.make_shot", refuse)
    assert run_command("scenes", "shot", _asset(tmp_path / "asset.usda"), "--out", tmp_path / "shot.usda") == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert "asset.usda: internal error: RuntimeError: Error in 'UsdGeomSetStageUpAxis': 'not X'" in line


def test_shot_keeps_every_root_prim_sublayer_and_light_of_the_asset(tmp_path, capsys):
    """A production asset: two root prims, its environment in a sublayer with a ground and a
    light of its own. The shot keeps all of it and adds no rig; --replace-lights swaps the
    asset's light for the rig."""
    env = Usd.Stage.CreateNew(str(tmp_path / "env.usda"))
    _leaf(env, "/Env/Ground")
    UsdLux.SphereLight.Define(env, "/Env/Key").AddTranslateOp().Set(Gf.Vec3d(0, 3, 0))
    env.GetRootLayer().Save()
    asset = Path(_asset(tmp_path / "asset.usda"))
    layer = Sdf.Layer.FindOrOpen(str(asset))
    layer.subLayerPaths.append("env.usda")
    layer.Save()
    stage = Usd.Stage.Open(str(asset))
    _leaf(stage, "/Props/Box")
    stage.GetRootLayer().Save()
    shot = tmp_path / "shot.usda"
    assert run_command("scenes", "shot", asset, "--out", shot) == 0
    out = capsys.readouterr().out
    assert "3 root prim(s)" in out and "kept the asset's 1 light(s): /Env/Key" in out and "rig" not in out
    scene = load_scene(shot)
    assert {m.path for m in scene.meshes} == {"/Asset/Geo", "/Props/Box", "/Env/Ground"}
    assert [l.path for l in scene.lights] == ["/Env/Key"]
    assert run_command("scenes", "shot", asset, "--out", shot, "--replace-lights", "--lights", "distant") == 0
    assert "deactivated the asset's 1 light(s)" in capsys.readouterr().out
    assert [l.path for l in load_scene(shot).lights] == ["/Shot/Lights/Distant"]


def test_usdz_package_with_its_texture(tmp_path):
    png = str(tmp_path / "wood.png")
    out = oiio.ImageOutput.create(png)
    out.open(png, oiio.ImageSpec(2, 1, 3, oiio.UINT8))
    out.write_image(np.array([[[255, 255, 255], [0, 0, 0]]], np.uint8))
    out.close()
    asset = _asset(tmp_path / "asset.usda", texture="wood.png")
    usdz = str(tmp_path / "asset.usdz")
    assert UsdUtils.CreateNewUsdzPackage(Sdf.AssetPath(asset), usdz)
    (tmp_path / "wood.png").unlink()  # only the package's copy remains
    shot = tmp_path / "shot.usda"
    assert run_command("scenes", "shot", usdz, "--out", shot) == 0
    scene = load_scene(shot)
    (tex,) = scene.textures
    assert "asset.usdz[" in tex.path and tex.pixels.reshape(-1, 3).tolist() == [[1, 1, 1], [0, 0, 0]]
    assert scene.meshes[0].albedo_texture == 0


def test_references_payloads_and_variants_compose(tmp_path):
    _asset(tmp_path / "part.usda")
    stage = minimal_stage(tmp_path / "s.usda")
    ref = stage.DefinePrim("/World/Ref")
    ref.GetReferences().AddReference("part.usda")
    pay = UsdGeom.Xform.Define(stage, "/World/Pay")
    pay.AddTranslateOp().Set(Gf.Vec3d(3, 0, 0))
    pay.GetPrim().GetPayloads().AddPayload("part.usda")
    choice = UsdGeom.Xform.Define(stage, "/World/Choice").GetPrim()
    variants = choice.GetVariantSets().AddVariantSet("shape")
    for name, maker in (("box", UsdGeom.Cube), ("ball", UsdGeom.Sphere)):
        variants.AddVariant(name)
        variants.SetVariantSelection(name)
        with variants.GetVariantEditContext():
            maker.Define(stage, "/World/Choice/Geo")
    variants.SetVariantSelection("box")
    scene = load_scene(save(stage))
    paths = {m.path for m in scene.meshes}
    assert {"/World/Ref/Geo", "/World/Pay/Geo", "/World/Choice/Geo"} <= paths
    box = next(m for m in scene.meshes if m.path == "/World/Choice/Geo")
    assert len(box.indices) == 12  # the cube variant: 6 quads
    pay_geo = next(m for m in scene.meshes if m.path == "/World/Pay/Geo")
    assert pay_geo.to_world[0][0, 3] == pytest.approx(3.0)


def test_scenes_check_lists_and_strict_refuses(tmp_path, capsys):
    stage = minimal_stage(tmp_path / "s.usda")
    for i in range(5):
        UsdGeom.Sphere.Define(stage, f"/World/Ball{i}").GetRadiusAttr().Set(0.1)
    path = save(stage)
    assert run_command("scenes", "check", path) == 0
    out = capsys.readouterr().out
    (line,) = [l for l in out.splitlines() if "implicit surface tessellated" in l]
    assert "approximated" in line and "x5" in line and "/World/Ball0" in line and "2 more prim(s)" in line
    assert run_command("scenes", "check", "--strict", path) == 1
    out = capsys.readouterr().out
    assert "FAIL" in out and "/World/Ball0" in out and "refused by --strict" in out


def test_blend_shape_applied_before_skinning_at_frame_zero(tmp_path):
    stage = _skinned_stage(tmp_path / "smile.usda")
    shape = UsdSkel.BlendShape.Define(stage, "/World/Char/Arm/Lift")
    shape.GetOffsetsAttr().Set(Vt.Vec3fArray([Gf.Vec3f(0, 0, 1)]))
    shape.GetPointIndicesAttr().Set(Vt.IntArray([1]))
    binding = UsdSkel.BindingAPI(stage.GetPrimAtPath("/World/Char/Arm"))
    binding.CreateBlendShapesAttr().Set(["lift"])
    binding.CreateBlendShapeTargetsRel().SetTargets([shape.GetPath()])
    anim = UsdSkel.Animation(stage.GetPrimAtPath("/World/Char/Skel/Anim"))
    anim.GetBlendShapesAttr().Set(["lift"])
    anim.GetBlendShapeWeightsAttr().Set(Vt.FloatArray([0.5]))
    scene = load_scene(save(stage))
    (arm,) = [m for m in scene.meshes if m.path == "/World/Char/Arm"]
    world = arm.positions.astype(np.float64) @ arm.to_world[0][:3, :3].T + arm.to_world[0][:3, 3]
    # point 1 (1, 1, 0) + 0.5 * (0, 0, 1), then the 90-degree turn of joint b: (1 - y, 1 + x, z)
    np.testing.assert_allclose(world[1], [1 - 1 + 5, 1 + 1, 0.5], atol=1e-5)
    assert "blend shapes" not in {a["kind"] for a in scene.approximations}


def test_moving_instances_get_a_table_per_frame(tmp_path):
    stage = minimal_stage(tmp_path / "pi.usda")
    stage.SetStartTimeCode(0), stage.SetEndTimeCode(1)
    pi = UsdGeom.PointInstancer.Define(stage, "/World/Scatter")
    _leaf(stage, "/World/Scatter/Protos/Geo")
    pi.GetPrototypesRel().SetTargets(["/World/Scatter/Protos"])
    pi.GetProtoIndicesAttr().Set([0, 0])
    pi.GetPositionsAttr().Set([(0, 0, 0), (1, 0, 0)], 0)
    pi.GetPositionsAttr().Set([(0, 1, 0), (1, 0, 0)], 1)
    scene = load_scene(save(stage))
    still, moving = scene.instances  # instance 1 holds still: a one-frame table; 0 moves
    assert still.to_world.shape == (1, 1, 4, 4) and still.to_world[0, 0, 0, 3] == 1 and not still.animated
    assert moving.to_world.shape == (2, 1, 4, 4) and moving.animated and scene.animated
    assert [moving.to_world[f, 0, 1, 3] for f in (0, 1)] == [0, 1]


def test_emissive_prototypes_stay_copies(tmp_path):
    """Every emissive world triangle is its own emitter record: emissive prototypes are copied."""
    stage = minimal_stage(tmp_path / "pi.usda")
    pi = UsdGeom.PointInstancer.Define(stage, "/World/Scatter")
    _leaf(stage, "/World/Scatter/Protos/Lamp/Geo")
    _leaf(stage, "/World/Scatter/Protos/Leaf/Geo")
    bind_preview_surface(stage, "/World/Scatter/Protos/Lamp/Geo", emissive=(2, 2, 2))
    pi.GetPrototypesRel().SetTargets(["/World/Scatter/Protos/Lamp", "/World/Scatter/Protos/Leaf"])
    pi.GetProtoIndicesAttr().Set([0, 1, 1, 0])
    pi.GetPositionsAttr().Set([(0, 0, 0), (1, 0, 0), (2, 0, 0), (3, 0, 0)])
    scene = load_scene(save(stage))
    (lamps,) = [m for m in scene.meshes if m.path.startswith("/World/Scatter")]
    assert lamps.path == "/World/Scatter/Protos/Lamp/Geo#instances" and len(lamps.indices) == 2 * 2
    assert [m.path for m in scene.prototypes] == ["/World/Scatter/Protos/Leaf/Geo"]
    assert scene.instance_count == 2
    notes = {a["kind"]: a["count"] for a in scene.approximations}
    assert notes["point instancer (copied)"] == 2 and notes["point instancer (instanced)"] == 2
