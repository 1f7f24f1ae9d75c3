"""Small stages authored at test time (tmp_path): a valid minimal scene and mutations of it."""

from __future__ import annotations

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdRender, UsdShade, Vt


def minimal_stage(path, *, camera=True, up="Y", mpu=1.0, resolution=(160, 120)) -> Usd.Stage:
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y if up == "Y" else UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, mpu)
    UsdGeom.Xform.Define(stage, "/World")
    if camera:
        cam = UsdGeom.Camera.Define(stage, "/World/Cam")
        cam.GetFocalLengthAttr().Set(20.0)
        cam.GetVerticalApertureAttr().Set(20.0)
        aspect = resolution[0] / resolution[1] if resolution else 16 / 9
        cam.GetHorizontalApertureAttr().Set(20.0 * aspect)
        cam.AddTranslateOp().Set(Gf.Vec3d(0, 1, 5))
    mesh = UsdGeom.Mesh.Define(stage, "/World/Floor")
    mesh.GetPointsAttr().Set([(-1, 0, 1), (1, 0, 1), (1, 0, -1), (-1, 0, -1)])
    mesh.GetFaceVertexCountsAttr().Set([4])
    mesh.GetFaceVertexIndicesAttr().Set([0, 1, 2, 3])
    mesh.GetSubdivisionSchemeAttr().Set("none")
    light = UsdLux.RectLight.Define(stage, "/World/Light")
    light.AddTranslateOp().Set(Gf.Vec3d(0, 2, 0))
    light.AddRotateXOp().Set(-90.0)
    if resolution:
        UsdRender.Settings.Define(stage, "/Render/Settings").GetResolutionAttr().Set(Gf.Vec2i(*resolution))
    return stage


def floor_from_above(path, resolution) -> Usd.Stage:
    """minimal_stage without its light, the camera 2.2 m straight above the 2 x 2 floor (y = 0):
    the floor fills the middle of every view (a closed form's test scene)."""
    st = minimal_stage(path, resolution=resolution)
    st.RemovePrim("/World/Light")
    cam = UsdGeom.Xformable(st.GetPrimAtPath("/World/Cam"))
    cam.ClearXformOpOrder()
    cam.AddTranslateOp().Set(Gf.Vec3d(0, 2.2, 0))
    cam.AddRotateXOp().Set(-90.0)
    return st


def bind_preview_surface(stage, prim_path, diffuse=None, emissive=None) -> UsdShade.Shader:
    mat = UsdShade.Material.Define(stage, "/World/Looks/M")
    shader = UsdShade.Shader.Define(stage, "/World/Looks/M/Surface")
    shader.CreateIdAttr("UsdPreviewSurface")
    if diffuse is not None:
        shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(*diffuse))
    if emissive is not None:
        shader.CreateInput("emissiveColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(*emissive))
    mat.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
    UsdShade.MaterialBindingAPI.Apply(stage.GetPrimAtPath(prim_path)).Bind(mat)
    return shader


def save(stage) -> str:
    stage.GetRootLayer().Save()
    return stage.GetRootLayer().realPath


BOX_POINTS = [(x, y, z) for z in (-1, 1) for y in (0, 2) for x in (-1, 1)]  # unit box on y = 0
BOX_FACES = [0, 2, 3, 1, 4, 5, 7, 6, 0, 1, 5, 4, 2, 6, 7, 3, 0, 4, 6, 2, 1, 3, 7, 5]  # 6 quads, outward


def _box(stage, path, half: float):
    """A box of half-width `half` standing on y = 0, a colour per vertex (corner albedo)."""
    box = UsdGeom.Mesh.Define(stage, path)
    box.GetPointsAttr().Set([(half * x, half * y, half * z) for x, y, z in BOX_POINTS])
    box.GetFaceVertexCountsAttr().Set([4] * 6)
    box.GetFaceVertexIndicesAttr().Set(BOX_FACES)
    box.GetSubdivisionSchemeAttr().Set("none")
    colours = [(0.2 + 0.6 * (i & 1), 0.2 + 0.3 * ((i >> 1) & 1), 0.9 - 0.5 * (i >> 2)) for i in range(8)]
    box.CreateDisplayColorPrimvar(UsdGeom.Tokens.vertex).Set([Gf.Vec3f(*c) for c in colours])
    return box


def scattered_boxes(path, positions, *, instanced: bool, half=0.1, moved=None, yaw_deg=None, resolution=(48, 36)):
    """The minimal stage (and a sun) plus boxes at `positions` ((N, 3) numpy): one PointInstancer of one box
    prototype (instanced) or the same boxes as separate meshes with the same transforms (not
    instanced), the reference an instancer must match. moved: positions at time code 1 (the
    stage then has frames 0 and 1); yaw_deg: (N,) turns about +Y, exact in half precision
    (multiples of 180 degrees), so both forms place the boxes to float rounding."""
    stage = minimal_stage(path, resolution=resolution)
    UsdLux.RectLight(stage.GetPrimAtPath("/World/Light")).GetIntensityAttr().Set(40.0)
    sun = UsdLux.DistantLight.Define(stage, "/World/Sun")  # its power scales with the scene's bounds
    sun.AddRotateXOp().Set(-60.0)
    sun.GetIntensityAttr().Set(3.0)
    sun.GetAngleAttr().Set(0.0)  # a delta sun, which every backend (and Mitsuba's reference) renders
    n = len(positions)
    if moved is not None:
        stage.SetStartTimeCode(0), stage.SetEndTimeCode(1)
    quats = None
    if yaw_deg is not None:
        half_turn = np.radians(np.asarray(yaw_deg, float)) / 2
        quats = [Gf.Quath(float(c), 0.0, float(s), 0.0) for c, s in zip(np.cos(half_turn), np.sin(half_turn))]
    if instanced:
        pi = UsdGeom.PointInstancer.Define(stage, "/World/Scatter")
        _box(stage, "/World/Scatter/Protos/Box", half)
        pi.GetPrototypesRel().SetTargets(["/World/Scatter/Protos/Box"])
        pi.GetProtoIndicesAttr().Set(Vt.IntArray.FromNumpy(np.zeros(n, np.int32)))
        if moved is None:
            pi.GetPositionsAttr().Set(Vt.Vec3fArray.FromNumpy(np.asarray(positions, np.float32)))
        else:
            for t, p in ((0, positions), (1, moved)):
                pi.GetPositionsAttr().Set(Vt.Vec3fArray.FromNumpy(np.asarray(p, np.float32)), t)
        if quats is not None:
            pi.GetOrientationsAttr().Set(quats)
        return save(stage)
    for i in range(n):
        box = _box(stage, f"/World/Box{i}", half)
        op = box.AddTranslateOp()
        if moved is None:
            op.Set(Gf.Vec3d(*map(float, np.float32(positions[i]))))
        else:
            for t, p in ((0, positions), (1, moved)):
                op.Set(Gf.Vec3d(*map(float, np.float32(p[i]))), t)
        if quats is not None:
            box.AddOrientOp(UsdGeom.XformOp.PrecisionHalf).Set(quats[i])
    return save(stage)
