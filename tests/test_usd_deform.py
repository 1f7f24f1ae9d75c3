"""Deforming meshes per time code: UsdSkel skinning and blend shapes evaluated at every frame,
time-sampled points, carried by the IR (Mesh.points_per_frame) and the interchange, seen by the
effect plan as motion and by the emitter records as moving emissive triangles."""

import math

import numpy as np
from pxr import Gf, Usd, UsdGeom, UsdSkel, Vt
from usd_builders import bind_preview_surface, minimal_stage, save

from core import interchange
from core.emitters import FIELDS, TYPE_CODE, emitter_records
from pipeline.plan import make_plan
from pipeline.usd.loader import load_scene

ANGLES = (0.0, 45.0, 90.0)  # joint b's turn about +z at time codes 0, 1, 2
WEIGHTS = (0.0, 0.5, 1.0)  # the blend shape's weight at the same time codes


def _animated_skinned_stage(path, *, blend_shape=False):
    """Two joints; the arm's three points are bound to joint b (at (0, 1, 0)), which turns about
    +z by ANGLES over three frames; the root sits at (5, 0, 0). Optionally a blend shape lifts
    point 1 by (0, 0, WEIGHTS[k]) before skinning."""
    stage = minimal_stage(path)
    stage.SetStartTimeCode(0), stage.SetEndTimeCode(2)
    root = UsdSkel.Root.Define(stage, "/World/Char")
    root.AddTranslateOp().Set(Gf.Vec3d(5.0, 0.0, 0.0))
    skel = UsdSkel.Skeleton.Define(stage, "/World/Char/Skel")
    skel.GetJointsAttr().Set(["a", "a/b"])
    identity, up = Gf.Matrix4d(1), Gf.Matrix4d().SetTranslate(Gf.Vec3d(0, 1, 0))
    skel.GetBindTransformsAttr().Set(Vt.Matrix4dArray([identity, up]))
    skel.GetRestTransformsAttr().Set(Vt.Matrix4dArray([identity, up]))
    anim = UsdSkel.Animation.Define(stage, "/World/Char/Skel/Anim")
    anim.GetJointsAttr().Set(["a", "a/b"])
    anim.GetTranslationsAttr().Set(Vt.Vec3fArray([Gf.Vec3f(0, 0, 0), Gf.Vec3f(0, 1, 0)]))
    anim.GetScalesAttr().Set(Vt.Vec3hArray([Gf.Vec3h(1, 1, 1)] * 2))
    for t, deg in enumerate(ANGLES):
        half = math.radians(deg) / 2
        turn = Gf.Quatf(math.cos(half), 0, 0, math.sin(half))
        anim.GetRotationsAttr().Set(Vt.QuatfArray([Gf.Quatf(1, 0, 0, 0), turn]), t)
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
    if blend_shape:
        shape = UsdSkel.BlendShape.Define(stage, "/World/Char/Arm/Lift")
        shape.GetOffsetsAttr().Set(Vt.Vec3fArray([Gf.Vec3f(0, 0, 1)]))
        shape.GetPointIndicesAttr().Set(Vt.IntArray([1]))
        binding.CreateBlendShapesAttr().Set(["lift"])
        binding.CreateBlendShapeTargetsRel().SetTargets([shape.GetPath()])
        anim.GetBlendShapesAttr().Set(["lift"])
        for t, w in enumerate(WEIGHTS):
            anim.GetBlendShapeWeightsAttr().Set(Vt.FloatArray([w]), t)
    return stage


def _arm(scene):
    (arm,) = [m for m in scene.meshes if m.path == "/World/Char/Arm"]
    return arm


def _usdskel_points(stage, t) -> np.ndarray:
    """UsdSkel's own answer at time code t, straight from usd-core (blend shapes, then skinning),
    moved to world by the skeleton's transform: what the loader must reproduce per frame."""
    cache = UsdSkel.Cache()
    root = UsdSkel.Root(stage.GetPrimAtPath("/World/Char"))
    cache.Populate(root, Usd.TraverseInstanceProxies())
    (binding,) = cache.ComputeSkelBindings(root, Usd.TraverseInstanceProxies())
    query = cache.GetSkelQuery(binding.GetSkeleton())
    (target,) = binding.GetSkinningTargets()
    points = Vt.Vec3fArray(target.GetPrim().GetAttribute("points").Get(t))
    if target.HasBlendShapes():
        shapes = UsdSkel.BlendShapeQuery(UsdSkel.BindingAPI(target.GetPrim()))
        weights = target.GetBlendShapeMapper().Remap(query.GetAnimQuery().ComputeBlendShapeWeights(t))
        sub = shapes.ComputeSubShapeWeights(weights)
        shapes.ComputeDeformedPoints(
            *sub, shapes.ComputeBlendShapePointIndices(), shapes.ComputeSubShapePointOffsets(), points
        )
    assert target.ComputeSkinnedPoints(query.ComputeSkinningTransforms(t), points, t)
    skel_world = UsdGeom.Xformable(binding.GetSkeleton().GetPrim()).ComputeLocalToWorldTransform(t)
    return np.array([skel_world.Transform(Gf.Vec3d(p)) for p in points])


def _world(mesh, frame) -> np.ndarray:
    return mesh.world_positions(frame)


def test_skinned_points_at_every_frame_equal_usdskel_and_the_closed_form(tmp_path):
    stage = _animated_skinned_stage(tmp_path / "walk.usda")
    scene = load_scene(save(stage))
    arm = _arm(scene)
    assert scene.frames == 3 and arm.points_per_frame.shape == (3, 3, 3) and arm.deforming and arm.animated
    rest = np.array([(0, 1, 0), (1, 1, 0), (1, 1, 1)], float)
    for k, deg in enumerate(ANGLES):
        np.testing.assert_allclose(_world(arm, k), _usdskel_points(stage, Usd.TimeCode(k)), atol=1e-6)
        # joint b turns by deg about +z through (0, 1, 0); the root moves everything by +5 in x
        c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
        x, y = rest[:, 0], rest[:, 1] - 1
        posed = np.stack([c * x - s * y + 5, s * x + c * y + 1, rest[:, 2]], 1)
        np.testing.assert_allclose(_world(arm, k), posed, atol=1e-5)
    assert not {"skinned mesh", "blend shapes"} & {a["kind"] for a in scene.approximations}


def test_blend_shape_weights_follow_the_time_code(tmp_path):
    stage = _animated_skinned_stage(tmp_path / "lift.usda", blend_shape=True)
    arm = _arm(load_scene(save(stage)))
    for k in range(3):
        np.testing.assert_allclose(_world(arm, k), _usdskel_points(stage, Usd.TimeCode(k)), atol=1e-6)
    # point 1's lift is the weight (z is untouched by the turn about +z)
    np.testing.assert_allclose(_world(arm, 0)[1, 2] + np.array(WEIGHTS), [_world(arm, k)[1, 2] for k in range(3)])


def test_interchange_round_trips_per_frame_points(tmp_path):
    scene = load_scene(save(_animated_skinned_stage(tmp_path / "walk.usda", blend_shape=True)))
    header = interchange.write(scene, tmp_path / "ix")
    assert header["version"] == 3
    index = [m.path for m in scene.meshes].index("/World/Char/Arm")
    assert [d["mesh"] for d in header["deforming_meshes"]] == [index]
    back = interchange.read(tmp_path / "ix")
    np.testing.assert_array_equal(back.meshes[index].points_per_frame, scene.meshes[index].points_per_frame)
    assert all(m.points_per_frame is None for i, m in enumerate(back.meshes) if i != index)
    assert interchange.scene_hash(back) == header["scene_hash"]


def test_plan_sees_a_deforming_mesh_as_motion(tmp_path):
    scene = load_scene(save(_animated_skinned_stage(tmp_path / "walk.usda")))
    assert not scene.camera_animated and all(np.allclose(m.to_world, m.to_world[:1]) for m in scene.meshes)
    plan = make_plan(scene)
    assert "temporal_delay" in plan.names("metrics") and "motion_vectors" in plan.names("passes")


def test_deforming_emissive_triangles_follow_their_points(tmp_path):
    """Emitter records are per frame: a deforming emissive mesh's triangle records are its
    frame's world triangles (corner p, edges a, b), with the frame's area."""
    stage = _animated_skinned_stage(tmp_path / "glow.usda")
    bind_preview_surface(stage, "/World/Char/Arm", emissive=(2.0, 2.0, 2.0))
    scene = load_scene(save(stage))
    arm = _arm(scene)
    for k in range(3):
        tri = _world(arm, k)[arm.indices[0].astype(np.int64)]
        records = emitter_records(scene, k)
        (row,) = records[records[:, 0] == TYPE_CODE["triangle"]]
        np.testing.assert_allclose(row[FIELDS["p"]], tri[0], atol=1e-5)
        np.testing.assert_allclose(row[FIELDS["a"]], tri[1] - tri[0], atol=1e-5)
        np.testing.assert_allclose(row[FIELDS["b"]], tri[2] - tri[0], atol=1e-5)
        area = 0.5 * np.linalg.norm(np.cross(tri[1] - tri[0], tri[2] - tri[0]))
        np.testing.assert_allclose(row[FIELDS["measure"]], area, rtol=1e-6)


def test_point_instancer_copies_of_a_deforming_prototype_deform(tmp_path):
    """A prototype with time-sampled points under a PointInstancer: the static instances (baked
    into one mesh) and a moving one each show the frame's points, moved by their transforms."""
    stage = minimal_stage(tmp_path / "pi.usda")
    stage.SetStartTimeCode(0), stage.SetEndTimeCode(1)
    pi = UsdGeom.PointInstancer.Define(stage, "/World/Scatter")
    leaf = UsdGeom.Mesh.Define(stage, "/World/Scatter/Protos/Geo")
    leaf.GetFaceVertexCountsAttr().Set([3])
    leaf.GetFaceVertexIndicesAttr().Set([0, 1, 2])
    leaf.GetPointsAttr().Set([(0, 0, 0), (0.2, 0, 0), (0, 0.2, 0)], 0)
    leaf.GetPointsAttr().Set([(0, 0, 0), (0.4, 0, 0), (0, 0.2, 0.1)], 1)
    pi.GetPrototypesRel().SetTargets(["/World/Scatter/Protos"])
    pi.GetProtoIndicesAttr().Set([0, 0, 0])
    pi.GetPositionsAttr().Set([(0, 0, 0), (1, 0, 0), (0, 0, 2)], 0)
    pi.GetPositionsAttr().Set([(0, 0, 0), (1, 0, 0), (0, 0, 3)], 1)  # instance 2 moves
    scene = load_scene(save(stage))
    copies = [m for m in scene.meshes if m.path.startswith("/World/Scatter")]
    frames = np.array([[(0, 0, 0), (0.2, 0, 0), (0, 0.2, 0)], [(0, 0, 0), (0.4, 0, 0), (0, 0.2, 0.1)]], float)
    offsets = {0: [(0, 0, 0), (1, 0, 0), (0, 0, 2)], 1: [(0, 0, 0), (1, 0, 0), (0, 0, 3)]}
    for k in range(2):
        world = np.concatenate([m.world_positions(k) for m in copies])
        expected = np.concatenate([frames[k] + np.asarray(o) for o in offsets[k]])
        got, want = np.round(world, 5), np.round(expected, 5)
        np.testing.assert_allclose(got[np.lexsort(got.T)], want[np.lexsort(want.T)], atol=1e-5)
    assert all(m.deforming for m in copies)


def test_python_reader_refuses_bad_deforming_meshes(tmp_path):
    import json

    import pytest

    scene = load_scene(save(_animated_skinned_stage(tmp_path / "walk.usda")))
    interchange.write(scene, tmp_path / "ix")
    header_path = tmp_path / "ix" / "scene.json"
    header = json.loads(header_path.read_text())
    header["deforming_meshes"][0]["mesh"] = 99
    header_path.write_text(json.dumps(header))
    with pytest.raises(interchange.InterchangeError, match="deforming_meshes: mesh 99"):
        interchange.read(tmp_path / "ix")
