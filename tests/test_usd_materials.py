"""Materials of real-world assets: GeomSubsets, displayColor at every interpolation, UsdUVTexture
(colour space, scale/bias, wrap, st primvar), ignored inputs and non-preview surfaces recorded."""

import numpy as np
import OpenImageIO as oiio
import pytest
from pxr import Gf, Sdf, UsdGeom, UsdShade
from usd_builders import minimal_stage, save

from core.ir import SceneError
from pipeline.usd.loader import load_scene


def _strip(stage, n=4):
    """/World/Floor as n unit quads in a row along +x (faces 0..n-1)."""
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/World/Floor"))
    pts = [(x, 0, z) for x in range(n + 1) for z in (0, -1)]
    mesh.GetPointsAttr().Set(pts)
    mesh.GetFaceVertexCountsAttr().Set([4] * n)
    mesh.GetFaceVertexIndicesAttr().Set([v for i in range(n) for v in (2 * i, 2 * i + 2, 2 * i + 3, 2 * i + 1)])
    return mesh


def _material(stage, name, diffuse):
    mat = UsdShade.Material.Define(stage, f"/World/Looks/{name}")
    shader = UsdShade.Shader.Define(stage, f"/World/Looks/{name}/Surface")
    shader.CreateIdAttr("UsdPreviewSurface")
    shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(*diffuse))
    mat.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
    return mat, shader


def test_geomsubsets_split_the_mesh_per_material(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda")
    mesh = _strip(stage)
    red, _ = _material(stage, "Red", (1, 0, 0))
    green, _ = _material(stage, "Green", (0, 1, 0))
    blue, _ = _material(stage, "Blue", (0, 0, 1))
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(blue)
    for name, faces, mat in (("Lid", [0, 1], red), ("Spout", [2], green)):
        subset = UsdGeom.Subset.CreateGeomSubset(mesh, name, "face", faces, "materialBind")
        UsdShade.MaterialBindingAPI.Apply(subset.GetPrim()).Bind(mat)
    scene = load_scene(save(stage))
    by_path = {m.path: m for m in scene.meshes}
    assert set(by_path) == {"/World/Floor/Lid", "/World/Floor/Spout", "/World/Floor"}
    assert by_path["/World/Floor/Lid"].albedo.tolist() == [1, 0, 0]
    assert by_path["/World/Floor/Spout"].albedo.tolist() == [0, 1, 0]
    assert by_path["/World/Floor"].albedo.tolist() == [0, 0, 1]
    assert [len(by_path[p].indices) for p in ("/World/Floor/Lid", "/World/Floor/Spout", "/World/Floor")] == [4, 2, 2]
    # the pieces cover the strip exactly: x ranges [0, 2], [2, 3], [3, 4]
    spans = {p: (m.positions[:, 0].min(), m.positions[:, 0].max()) for p, m in by_path.items()}
    assert spans == {"/World/Floor/Lid": (0, 2), "/World/Floor/Spout": (2, 3), "/World/Floor": (3, 4)}


@pytest.mark.parametrize("interpolation", ["constant", "uniform", "vertex", "faceVarying"])
@pytest.mark.parametrize("indexed", [False, True])
def test_display_colour_at_each_interpolation(tmp_path, interpolation, indexed):
    stage = minimal_stage(tmp_path / "s.usda")
    mesh = _strip(stage, 2)
    count = {"constant": 1, "uniform": 2, "vertex": 6, "faceVarying": 8}[interpolation]
    colours = np.random.default_rng(1).uniform(0, 1, (count, 3))
    pv = mesh.GetDisplayColorPrimvar()
    pv.SetInterpolation(interpolation)
    if indexed:  # author the values reversed and index them back into order
        pv.Set([Gf.Vec3f(*c) for c in colours[::-1]])
        pv.SetIndices(list(range(count))[::-1])
    else:
        pv.Set([Gf.Vec3f(*c) for c in colours])
    (m,) = load_scene(save(stage)).meshes
    if interpolation == "constant":
        assert m.corner_albedo is None and m.albedo == pytest.approx(colours[0])
        return
    assert m.corner_albedo.shape == (4, 3, 3)
    face_of_tri = [0, 0, 1, 1]
    indices = np.array([0, 2, 3, 1, 2, 4, 5, 3])
    points = np.array(mesh.GetPointsAttr().Get())
    for t in range(4):
        for c in range(3):
            vertex = m.indices[t, c]
            point = m.positions[vertex]
            # which face-vertex of face face_of_tri[t] has this point?
            f = face_of_tri[t]
            corner = next(4 * f + k for k in range(4) if np.allclose(points[indices[4 * f + k]], point))
            key = {"uniform": f, "vertex": indices[corner], "faceVarying": corner}[interpolation]
            expected = colours[key]
            assert m.corner_albedo[t, c] == pytest.approx(expected, abs=1e-6)


def _texture_network(
    stage, mesh, image, *, colour_space=None, scale=None, bias=None, wrap=None, varname="st", token_file=False
):
    mat, surface = _material(stage, "Tex", (0.5, 0.5, 0.5))
    tex = UsdShade.Shader.Define(stage, "/World/Looks/Tex/Image")
    tex.CreateIdAttr("UsdUVTexture")
    if token_file:
        tex.CreateInput("file", Sdf.ValueTypeNames.Token).Set(image)
    else:
        tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(image)
    if colour_space:
        tex.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set(colour_space)
    if scale:
        tex.CreateInput("scale", Sdf.ValueTypeNames.Float4).Set(Gf.Vec4f(*scale))
    if bias:
        tex.CreateInput("bias", Sdf.ValueTypeNames.Float4).Set(Gf.Vec4f(*bias))
    if wrap:
        tex.CreateInput("wrapS", Sdf.ValueTypeNames.Token).Set(wrap)
    reader = UsdShade.Shader.Define(stage, "/World/Looks/Tex/St")
    reader.CreateIdAttr("UsdPrimvarReader_float2")
    reader.CreateInput("varname", Sdf.ValueTypeNames.Token).Set(varname)
    tex.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(
        reader.CreateOutput("result", Sdf.ValueTypeNames.Float2)
    )
    surface.GetInput("diffuseColor").ConnectToSource(tex.CreateOutput("rgb", Sdf.ValueTypeNames.Float3))
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(mat)
    return tex


def _write_png(path, rgb8):
    out = oiio.ImageOutput.create(str(path))
    out.open(str(path), oiio.ImageSpec(rgb8.shape[1], rgb8.shape[0], 3, oiio.UINT8))
    out.write_image(rgb8)
    out.close()
    return str(path)


def _srgb_to_linear(c):
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


IMAGE = np.array(
    [
        [[255, 0, 0], [0, 255, 0]],  # top row: red, green
        [[0, 0, 255], [128, 128, 128]],
    ],
    np.uint8,
)


@pytest.mark.parametrize("token_file", [False, True])
def test_uv_texture_decoded_scaled_and_coordinates_per_corner(tmp_path, token_file):
    _write_png(tmp_path / "albedo.png", IMAGE)
    stage = minimal_stage(tmp_path / "s.usda")
    mesh = _strip(stage, 1)
    _texture_network(
        stage,
        mesh,
        "albedo.png",
        scale=(0.5, 0.5, 0.5, 1),
        bias=(0.1, 0, 0, 0),
        wrap="clamp",
        varname="uvMap",
        token_file=token_file,
    )
    st = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar(
        "uvMap", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.faceVarying
    )
    st.Set([(0, 0), (1, 0), (1, 1), (0, 1)])
    st.SetIndices([0, 1, 2, 3])
    scene = load_scene(save(stage))
    (m,) = scene.meshes
    (tex,) = scene.textures
    assert tex.path.endswith("albedo.png") and tex.wrap_s == "clamp" and tex.wrap_t == "repeat"
    expected = _srgb_to_linear(IMAGE / 255.0) * 0.5 + np.array([0.1, 0, 0])  # 8-bit: auto = sRGB
    assert tex.pixels == pytest.approx(expected.astype(np.float32), abs=1e-5)
    assert m.albedo_texture == 0 and m.albedo.tolist() == [1, 1, 1] and m.corner_albedo is None
    assert m.uvs.shape == (2, 3, 2)
    # each corner's uv is the one authored at that face-vertex: uv = (x, -z) on this quad
    corners = m.positions[m.indices.astype(np.int64)]
    assert m.uvs == pytest.approx(np.stack([corners[..., 0], -corners[..., 2]], -1))


def test_float_texture_is_raw_and_missing_file_uses_fallback(tmp_path):
    exr = str(tmp_path / "lin.exr")
    data = np.full((2, 3, 3), 0.25, np.float32)
    out = oiio.ImageOutput.create(exr)
    out.open(exr, oiio.ImageSpec(3, 2, 3, oiio.FLOAT))
    out.write_image(data)
    out.close()
    stage = minimal_stage(tmp_path / "s.usda")
    mesh = _strip(stage, 1)
    _texture_network(stage, mesh, "lin.exr")
    UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.vertex).Set(
        [(0, 0)] * 4
    )
    path = save(stage)
    assert load_scene(path).textures[0].pixels == pytest.approx(data)
    tex = UsdShade.Shader(stage.GetPrimAtPath("/World/Looks/Tex/Image"))
    tex.GetInput("file").Set("gone.png")
    tex.CreateInput("fallback", Sdf.ValueTypeNames.Float4).Set(Gf.Vec4f(0.3, 0.2, 0.1, 1))
    scene = load_scene(save(stage))
    assert scene.textures[0].pixels.reshape(-1).tolist() == pytest.approx([0.3, 0.2, 0.1])
    assert "missing texture" in {a["kind"] for a in scene.approximations}


def test_emissive_texture_makes_a_textured_emitter(tmp_path):
    image = _write_png(tmp_path / "glow.png", IMAGE)
    stage = minimal_stage(tmp_path / "s.usda")
    mesh = _strip(stage, 1)
    tex = _texture_network(stage, mesh, "glow.png", colour_space="raw")
    surface = UsdShade.Shader(stage.GetPrimAtPath("/World/Looks/Tex/Surface"))
    surface.CreateInput("emissiveColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(tex.GetOutput("rgb"))
    path = save(stage)
    # without texture coordinates: the mean colour, recorded
    scene = load_scene(path)
    assert scene.meshes[0].emission == pytest.approx((IMAGE / 255.0).reshape(-1, 3).mean(0), abs=1e-6)
    assert scene.meshes[0].emission_texture is None
    assert "emissive texture without coordinates" in {a["kind"] for a in scene.approximations}
    # with them: the texture is the radiance (emission 1 x texel), nothing approximated about it
    UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.vertex).Set(
        [(0, 0), (1, 0), (1, 1), (0, 1)]
    )
    scene = load_scene(save(stage))
    (m,) = scene.meshes
    assert m.emission.tolist() == [1, 1, 1] and m.emission_texture == m.albedo_texture == 0 and m.uvs is not None
    assert scene.textures[0].pixels == pytest.approx((IMAGE / 255.0).astype(np.float32), abs=1e-6)
    assert not {a["kind"] for a in scene.approximations} & {"emissive texture", "emissive texture without coordinates"}
    assert image


def test_ignored_inputs_and_non_preview_surfaces_recorded(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda")
    mesh = _strip(stage, 2)
    mat, surface = _material(stage, "Glass", (0.2, 0.4, 0.6))
    surface.CreateInput("opacity", Sdf.ValueTypeNames.Float).Set(0.5)
    surface.CreateInput("metallic", Sdf.ValueTypeNames.Float).Set(1.0)
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(mat)
    other = UsdShade.Material.Define(stage, "/World/Looks/Mtlx")
    shader = UsdShade.Shader.Define(stage, "/World/Looks/Mtlx/Std")
    shader.CreateIdAttr("ND_standard_surface_surfaceshader")
    other.CreateSurfaceOutput("mtlx").ConnectToSource(shader.ConnectableAPI(), "out")
    box = UsdGeom.Cube.Define(stage, "/World/Box")
    box.GetSizeAttr().Set(0.2)
    UsdShade.MaterialBindingAPI.Apply(box.GetPrim()).Bind(other)
    scene = load_scene(save(stage))
    kinds = {a["kind"]: a for a in scene.approximations}
    assert kinds["opacity ignored"]["prims"] == ["/World/Looks/Glass/Surface"]
    assert kinds["metallic ignored"]["prims"] == ["/World/Looks/Glass/Surface"]
    assert kinds["material without UsdPreviewSurface"]["prims"] == ["/World/Looks/Mtlx"]
    albedo = {m.path: m.albedo.tolist() for m in scene.meshes}
    assert albedo["/World/Floor"] == pytest.approx([0.2, 0.4, 0.6])
    assert albedo["/World/Box"] == pytest.approx([0.18] * 3)


def test_material_connection_cycle_is_named(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda")
    mat, surface = _material(stage, "Loop", (0.5, 0.5, 0.5))
    UsdShade.MaterialBindingAPI.Apply(stage.GetPrimAtPath("/World/Floor")).Bind(mat)
    a = UsdShade.Shader.Define(stage, "/World/Looks/Loop/A")
    b = UsdShade.Shader.Define(stage, "/World/Looks/Loop/B")
    for node in (a, b):
        node.CreateIdAttr("UsdPrimvarReader_float3")
    a_out = a.CreateOutput("result", Sdf.ValueTypeNames.Float3)
    b_out = b.CreateOutput("result", Sdf.ValueTypeNames.Float3)
    a.CreateInput("fallback", Sdf.ValueTypeNames.Float3).ConnectToSource(b_out)
    b.CreateInput("fallback", Sdf.ValueTypeNames.Float3).ConnectToSource(a_out)
    surface.GetInput("diffuseColor").ConnectToSource(a_out)
    with pytest.raises(
        SceneError, match=r"connection cycle: /World/Looks/Loop/A -> /World/Looks/Loop/B -> /World/Looks/Loop/A"
    ):
        load_scene(save(stage))


def test_texture_st_not_from_a_reader_uses_primvars_st(tmp_path):
    _write_png(tmp_path / "albedo.png", IMAGE)
    stage = minimal_stage(tmp_path / "s.usda")
    mesh = _strip(stage, 1)
    tex = _texture_network(stage, mesh, "albedo.png")
    tex.GetInput("st").GetAttr().ClearConnections()
    UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.uniform).Set(
        [(0.25, 0.75)]
    )
    scene = load_scene(save(stage))
    assert scene.meshes[0].uvs == pytest.approx(np.full((2, 3, 2), [0.25, 0.75]))
    record = {a["kind"]: a for a in scene.approximations}["texture coordinates assumed"]
    assert record["prims"] == ["/World/Floor"]


def test_diffuse_from_a_primvar_reader_gives_corner_colours(tmp_path):
    stage = minimal_stage(tmp_path / "s.usda")
    mesh = _strip(stage, 2)
    mat, surface = _material(stage, "Painted", (0.5, 0.5, 0.5))
    reader = UsdShade.Shader.Define(stage, "/World/Looks/Painted/Paint")
    reader.CreateIdAttr("UsdPrimvarReader_float3")
    reader.CreateInput("varname", Sdf.ValueTypeNames.String).Set("paint")
    surface.GetInput("diffuseColor").ConnectToSource(reader.CreateOutput("result", Sdf.ValueTypeNames.Float3))
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(mat)
    UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("paint", Sdf.ValueTypeNames.Color3fArray, UsdGeom.Tokens.uniform).Set(
        [(1, 0, 0), (0, 0, 1)]
    )
    (m,) = load_scene(save(stage)).meshes
    assert m.corner_albedo[:, 0].tolist() == [[1, 0, 0], [1, 0, 0], [0, 0, 1], [0, 0, 1]]
