"""Small stages authored at test time (tmp_path): a valid minimal scene and mutations of it."""

from __future__ import annotations

from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdRender, UsdShade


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
