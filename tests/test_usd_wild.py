"""Real-world USD geometry: n-gons (planar and not), holes, subdivision cages, authored normals,
implicit gprims, unsupported prims skipped and recorded; each against a closed form."""

import math

import numpy as np
import pytest
from pxr import Gf, Sdf, UsdGeom
from usd_builders import minimal_stage, save

from core.ir import SceneError
from pipeline.usd.loader import load_scene
from pipeline.usd.triangulate import nonplanar_faces, triangulate


def _areas(points, tris):
    p = points[tris]
    return 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)


def _signed_z(points, tris):
    p = points[tris]
    return np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])[:, 2]


def _star(k: int, inner: float = 0.4):
    """A concave star with k tips (2k vertices) in the z=0 plane, counter-clockwise."""
    a = np.arange(2 * k) * math.pi / k
    r = np.where(np.arange(2 * k) % 2 == 0, 1.0, inner)
    return np.stack([r * np.cos(a), r * np.sin(a), np.zeros(2 * k)], 1)


def _shoelace(ring):
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


@pytest.mark.parametrize("k", [3, 5, 12, 300])
def test_concave_ngon_area_preserved_and_winding_kept(k):
    ring = _star(k)
    n = len(ring)
    tri = triangulate(ring, np.array([n]), np.arange(n))
    tris = tri.vertices(np.arange(n))
    assert len(tris) == n - 2
    assert _areas(ring, tris).sum() == pytest.approx(_shoelace(ring), rel=1e-12)
    # counter-clockwise polygon -> every triangle counter-clockwise (no flipped ear)
    assert np.all(_signed_z(ring, tris) > 0)


def test_groups_of_sizes_keep_face_order():
    ring5, quad = _star(3)[:5], np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.0]])
    points = np.concatenate([quad, ring5 + [3, 0, 0], quad[:3] + [0, 3, 0]])
    counts = np.array([4, 5, 3, 4])
    indices = np.concatenate([np.arange(4), 4 + np.arange(5), 9 + np.arange(3), np.arange(4)])
    tri = triangulate(points, counts, indices)
    assert tri.faces.tolist() == [0, 0, 1, 1, 1, 2, 3, 3]
    assert np.all(np.isin(tri.corners[tri.faces == 1], np.arange(4, 9)))


def test_nonplanar_polygon_triangulated_and_recorded(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda")
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/World/Floor"))
    ring = [(math.cos(a), 0.3 * (i % 2), math.sin(a)) for i, a in enumerate(np.linspace(0, 2 * math.pi, 7)[:-1])]
    mesh.GetPointsAttr().Set(ring)
    mesh.GetFaceVertexCountsAttr().Set([6])
    mesh.GetFaceVertexIndicesAttr().Set(list(range(6)))
    scene = load_scene(save(stage))
    (floor,) = scene.meshes
    assert floor.indices.shape == (4, 3)
    record = {a["kind"]: a for a in scene.approximations}["non-planar polygons"]
    assert record["prims"] == ["/World/Floor"] and record["count"] == 1
    assert len(nonplanar_faces(np.array(ring), np.array([6]), np.arange(6))) == 1


def test_holes_are_not_rendered(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda")
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/World/Floor"))
    mesh.GetPointsAttr().Set([(0, 0, 0), (1, 0, 0), (1, 0, -1), (0, 0, -1), (2, 0, 0), (2, 0, -1)])
    mesh.GetFaceVertexCountsAttr().Set([4, 4])
    mesh.GetFaceVertexIndicesAttr().Set([0, 1, 2, 3, 1, 4, 5, 2])
    mesh.GetHoleIndicesAttr().Set([0])
    (floor,) = load_scene(save(stage)).meshes
    world = floor.positions[floor.indices]
    assert len(floor.indices) == 2 and np.all(world[..., 0] >= 1.0)


def test_hole_index_out_of_range_is_named(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda")
    UsdGeom.Mesh(stage.GetPrimAtPath("/World/Floor")).GetHoleIndicesAttr().Set([3])
    with pytest.raises(SceneError, match=r"/World/Floor\.holeIndices"):
        load_scene(save(stage))


def test_left_handed_orientation_flag(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda")
    UsdGeom.Mesh(stage.GetPrimAtPath("/World/Floor")).GetOrientationAttr().Set("leftHanded")
    assert load_scene(save(stage)).meshes[0].left_handed


def test_authored_subdivision_and_normals_recorded_fallback_scheme_not(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda")
    floor = UsdGeom.Mesh(stage.GetPrimAtPath("/World/Floor"))
    floor.GetSubdivisionSchemeAttr().Set("catmullClark")
    floor.GetNormalsAttr().Set([(0, 1, 0)] * 4)
    plain = UsdGeom.Mesh.Define(stage, "/World/Plain")  # scheme left at its fallback
    plain.GetPointsAttr().Set([(0, 1, 0), (1, 1, 0), (1, 2, 0)])
    plain.GetFaceVertexCountsAttr().Set([3])
    plain.GetFaceVertexIndicesAttr().Set([0, 1, 2])
    records = {a["kind"]: a for a in load_scene(save(stage)).approximations}
    assert records["subdivision surface"]["prims"] == ["/World/Floor"]
    assert "refine level 0" in records["subdivision surface"]["what"]
    assert records["authored normals"]["prims"] == ["/World/Floor"]
    assert "geometric normals used" in records["authored normals"]["what"]


def test_implicit_gprims_tessellated_to_their_closed_form_areas(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda")
    UsdGeom.Cube.Define(stage, "/World/Cube").GetSizeAttr().Set(2.0)
    UsdGeom.Sphere.Define(stage, "/World/Sphere").GetRadiusAttr().Set(1.0)
    cyl = UsdGeom.Cylinder.Define(stage, "/World/Cylinder")
    cyl.GetRadiusAttr().Set(1.0), cyl.GetHeightAttr().Set(2.0), cyl.GetAxisAttr().Set("Y")
    cone = UsdGeom.Cone.Define(stage, "/World/Cone")
    cone.GetRadiusAttr().Set(1.0), cone.GetHeightAttr().Set(1.0)
    cap = UsdGeom.Capsule.Define(stage, "/World/Capsule")
    cap.GetRadiusAttr().Set(0.5), cap.GetHeightAttr().Set(1.0), cap.GetAxisAttr().Set("X")
    scene = load_scene(save(stage))
    area = {m.path: _areas(m.positions.astype(np.float64), m.indices.astype(np.int64)).sum() for m in scene.meshes}
    # a 32-gon's perimeter/area are below the circle's by at most 1 - cos(pi/32) ~ 0.5 %
    assert area["/World/Cube"] == pytest.approx(24.0)
    assert area["/World/Sphere"] == pytest.approx(4 * math.pi, rel=0.02)
    assert area["/World/Cylinder"] == pytest.approx(2 * math.pi * 2 + 2 * math.pi, rel=0.01)
    assert area["/World/Cone"] == pytest.approx(math.pi * (1 + math.sqrt(2)), rel=0.01)
    assert area["/World/Capsule"] == pytest.approx(2 * math.pi * 0.5 * 1 + 4 * math.pi * 0.25, rel=0.02)
    cyl_mesh = next(m for m in scene.meshes if m.path == "/World/Cylinder")
    assert np.ptp(cyl_mesh.positions[:, 1]) == pytest.approx(2.0)  # axis Y honoured
    # outward winding: each face's normal points away from the centre
    for m in scene.meshes:
        if m.path == "/World/Floor":
            continue
        p = m.positions.astype(np.float64)[m.indices.astype(np.int64)]
        n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        keep = np.linalg.norm(n, axis=1) > 1e-9
        assert np.all(np.einsum("tc,tc->t", n[keep], p[keep].mean(1)) > 0), m.path
    kinds = {a["kind"]: a for a in scene.approximations}
    assert len(kinds["implicit surface tessellated"]["prims"]) == 5


def test_unrenderable_prims_recorded_and_the_rest_renders(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda")
    UsdGeom.Points.Define(stage, "/World/Dust").GetPointsAttr().Set([(0, 0, 0)])
    nurbs = UsdGeom.NurbsPatch.Define(stage, "/World/Patch")
    stage.DefinePrim("/World/Gizmo", "SomeStudioType")
    scene = load_scene(save(stage))
    kinds = {a["kind"]: a["prims"] for a in scene.approximations}
    assert kinds["unsupported: Points"] == ["/World/Dust"]
    assert kinds["unsupported: NurbsPatch"] == [str(nurbs.GetPath())]
    assert kinds["unknown prim type"] == ["/World/Gizmo"]
    assert [m.path for m in scene.meshes] == ["/World/Floor"] and len(scene.lights) == 1


def test_time_sampled_points_deform_the_mesh_per_frame(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda")
    stage.SetStartTimeCode(0), stage.SetEndTimeCode(2)
    attr = UsdGeom.Mesh(stage.GetPrimAtPath("/World/Floor")).GetPointsAttr()
    attr.Set([(-1, 0, 1), (1, 0, 1), (1, 0, -1), (-1, 0, -1)], 0)
    attr.Set([(-5, 0, 1), (1, 0, 1), (1, 0, -1), (-1, 0, -1)], 2)
    scene = load_scene(save(stage))
    (floor,) = scene.meshes
    assert floor.positions[:, 0].min() == -1.0 and floor.deforming and scene.animated
    # frame 1 lies between the samples: USD interpolates linearly, as every reader sees it
    np.testing.assert_array_equal(floor.points_per_frame[:, 0, 0], [-1.0, -3.0, -5.0])
    np.testing.assert_array_equal(floor.local_positions(0), floor.positions)
    assert "time-sampled geometry" not in {a["kind"] for a in scene.approximations}


def test_scene_graph_instances_load_through_instance_proxies(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda")
    proto = UsdGeom.Xform.Define(stage, "/Protos/Box")
    UsdGeom.Cube.Define(stage, "/Protos/Box/Geo").GetSizeAttr().Set(0.2)
    stage.GetPrimAtPath("/Protos").SetSpecifier(Sdf.SpecifierClass)
    for i in range(3):
        inst = UsdGeom.Xform.Define(stage, f"/World/Box{i}")
        inst.AddTranslateOp().Set(Gf.Vec3d(i, 0.5, 0))
        inst.GetPrim().GetReferences().AddInternalReference(proto.GetPath())
        inst.GetPrim().SetInstanceable(True)
    scene = load_scene(save(stage))
    boxes = sorted((m for m in scene.meshes if m.path != "/World/Floor"), key=lambda m: m.path)
    assert [m.path for m in boxes] == [f"/World/Box{i}/Geo" for i in range(3)]
    assert [m.to_world[0][0, 3] for m in boxes] == pytest.approx([0, 1, 2])


def test_usd_warnings_summarised_once_not_printed(tmp_path, capfd):
    stage = minimal_stage(tmp_path / "s.usda")
    for i in range(30):
        stage.DefinePrim(f"/World/Missing{i}").GetReferences().AddReference("nowhere.usda")
    path = save(stage)
    capfd.readouterr()
    scene = load_scene(path)
    assert "nowhere.usda" not in capfd.readouterr().err
    note = {a["kind"]: a for a in scene.approximations}["USD warnings"]
    assert note["note"] and note["count"] == 30
    assert "1 distinct" in note["what"] and "Could not open asset" in note["what"]
    load_scene(path, strict=True)  # a note, not an approximation: strict loads it


def test_usd_warnings_shown_briefly_when_the_load_fails(tmp_path, capfd):
    stage = minimal_stage(tmp_path / "s.usda")
    stage.RemovePrim("/World/Light")
    for i in range(30):
        stage.DefinePrim(f"/World/Missing{i}").GetReferences().AddReference("lights.usda")
    path = save(stage)
    capfd.readouterr()
    with pytest.raises(SceneError, match="no light"):
        load_scene(path)
    err = capfd.readouterr().err.splitlines()
    assert len(err) == 1 and "Could not open asset" in err[0] and "(x30)" in err[0]
