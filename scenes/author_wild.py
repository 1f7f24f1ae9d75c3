"""Author the real-world-style scenes: `python -m scenes.author_wild` (re)writes scenes/usd/shader_ball.usda and its texture.

They are built the way DCC exports arrive, not the way scenes/author.py builds the bundled
ones: quads and n-gons (some non-planar), GeomSubsets with per-face materials, a textured
UsdPreviewSurface read through a UsdPrimvarReader_float2, per-face displayColor, and the
subdivision scheme left at USD's fallback. Not part of the default batch (scenes/usd/) until
every backend samples textures and corner colours.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, UsdGeom, UsdShade, Vt

from scenes.author import camera, material, new_stage, quad, rect_light, write_scenes

OUT = Path(__file__).resolve().parent / "usd"  # bundled beside the authored scenes: the default batch runs it
CHECKER = "textures/checker.png"


def write_checker(path: Path, size: int = 16, cells: int = 4) -> None:
    """An sRGB 8-bit checker: warm orange and off-white cells."""
    import OpenImageIO as oiio

    y, x = np.mgrid[:size, :size] // (size // cells)
    rgb = np.where(((x + y) % 2 == 0)[..., None], [230, 120, 40], [235, 235, 225]).astype(np.uint8)
    path.parent.mkdir(parents=True, exist_ok=True)
    out = oiio.ImageOutput.create(str(path))
    out.open(str(path), oiio.ImageSpec(size, size, 3, oiio.UINT8))
    out.write_image(rgb)
    out.close()


def ball_geometry(radius: float, segments: int = 24, rings: int = 12):
    """A UV sphere of quads (triangles at the poles) with faceVarying st; the equator band is
    twisted so its quads are not planar, as exported subdivision cages often are."""
    points = [(0.0, -radius, 0.0)]
    for i in range(1, rings):
        theta = -math.pi / 2 + math.pi * i / rings
        twist = 0.5 * math.pi / segments if i == rings // 2 else 0.0
        for j in range(segments):
            phi = 2 * math.pi * j / segments + twist
            points.append(
                (
                    radius * math.cos(theta) * math.cos(phi),
                    radius * math.sin(theta),
                    -radius * math.cos(theta) * math.sin(phi),
                )
            )
    points.append((0.0, radius, 0.0))
    ring = lambda i, j: 1 + (i - 1) * segments + j % segments  # noqa: E731
    counts, indices, st = [], [], []
    for i in range(rings):
        for j in range(segments):
            u0, u1, v0, v1 = j / segments, (j + 1) / segments, i / rings, (i + 1) / rings
            if i == 0:
                face, uv = [0, ring(1, j + 1), ring(1, j)], [(u0, v0), (u1, v1), (u0, v1)]
            elif i == rings - 1:
                face, uv = [ring(i, j), ring(i, j + 1), len(points) - 1], [(u0, v0), (u1, v0), (u0, v1)]
            else:
                face = [ring(i, j), ring(i, j + 1), ring(i + 1, j + 1), ring(i + 1, j)]
                uv = [(u0, v0), (u1, v0), (u1, v1), (u0, v1)]
            counts.append(len(face)), indices.extend(face), st.extend(uv)
    return points, counts, indices, st


def pedestal_geometry(radius: float, height: float, sides: int = 20):
    """A prism with two planar `sides`-gon caps and quad sides (outward, counter-clockwise)."""
    a = 2 * math.pi * np.arange(sides) / sides
    bottom = [(radius * math.cos(t), 0.0, -radius * math.sin(t)) for t in a]
    top = [(x, height, z) for x, _, z in bottom]
    counts = [sides, sides] + [4] * sides
    indices = list(range(sides))[::-1] + [sides + k for k in range(sides)]
    for k in range(sides):
        indices += [k, (k + 1) % sides, sides + (k + 1) % sides, sides + k]
    return bottom + top, counts, indices


def textured_material(stage, name: str) -> UsdShade.Material:
    mat = UsdShade.Material.Define(stage, f"/World/Looks/{name}")
    surface = UsdShade.Shader.Define(stage, f"/World/Looks/{name}/Surface")
    surface.CreateIdAttr("UsdPreviewSurface")
    tex = UsdShade.Shader.Define(stage, f"/World/Looks/{name}/Checker")
    tex.CreateIdAttr("UsdUVTexture")
    tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(CHECKER)
    tex.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set("sRGB")
    tex.CreateInput("wrapS", Sdf.ValueTypeNames.Token).Set("repeat")
    tex.CreateInput("wrapT", Sdf.ValueTypeNames.Token).Set("repeat")
    reader = UsdShade.Shader.Define(stage, f"/World/Looks/{name}/St")
    reader.CreateIdAttr("UsdPrimvarReader_float2")
    reader.CreateInput("varname", Sdf.ValueTypeNames.Token).Set("st")
    tex.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(
        reader.CreateOutput("result", Sdf.ValueTypeNames.Float2)
    )
    surface.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(
        tex.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
    )
    mat.CreateSurfaceOutput().ConnectToSource(surface.ConnectableAPI(), "surface")
    return mat


def shader_ball():
    stage = new_stage(
        "shader_ball",
        "a shader-ball-like asset as DCCs export it: n-gon and "
        "non-planar quads, GeomSubsets (textured upper half, red lower half), "
        "per-face displayColor on the pedestal, three coloured rect lights",
        folder=OUT,
    )
    points, counts, indices, st = ball_geometry(0.5)
    ball = UsdGeom.Mesh.Define(stage, "/World/Ball")  # subdivisionScheme: USD's fallback
    ball.GetPointsAttr().Set(Vt.Vec3fArray([Gf.Vec3f(*p) for p in points]))
    ball.GetFaceVertexCountsAttr().Set(counts)
    ball.GetFaceVertexIndicesAttr().Set(indices)
    ball.AddTranslateOp().Set(Gf.Vec3d(0, 0.9, 0))
    UsdGeom.PrimvarsAPI(ball).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.faceVarying).Set(
        st
    )
    faces = len(counts)
    upper = list(range(faces // 2, faces))
    binding = UsdShade.MaterialBindingAPI.Apply(ball.GetPrim())
    binding.Bind(material(stage, "red", (0.63, 0.065, 0.05)))
    subset = UsdGeom.Subset.CreateGeomSubset(ball, "Upper", "face", upper, "materialBind", "nonOverlapping")
    UsdShade.MaterialBindingAPI.Apply(subset.GetPrim()).Bind(textured_material(stage, "checker"))
    p_points, p_counts, p_indices = pedestal_geometry(0.3, 0.4)
    pedestal = UsdGeom.Mesh.Define(stage, "/World/Pedestal")
    pedestal.GetPointsAttr().Set(Vt.Vec3fArray([Gf.Vec3f(*p) for p in p_points]))
    pedestal.GetFaceVertexCountsAttr().Set(p_counts)
    pedestal.GetFaceVertexIndicesAttr().Set(p_indices)
    pedestal.GetSubdivisionSchemeAttr().Set("none")
    shade = np.linspace(0.2, 0.8, len(p_counts))
    colour = pedestal.GetDisplayColorPrimvar()
    colour.SetInterpolation(UsdGeom.Tokens.uniform)
    colour.Set(Vt.Vec3fArray([Gf.Vec3f(float(s), 0.5, float(1 - s)) for s in shade]))
    quad(stage, "/World/Floor", (-3, 0, 3), (6, 0, 0), (0, 0, -6), material(stage, "grey", (0.5, 0.5, 0.5)))
    rect_light(stage, "/World/Lights/key", (1.5, 2.5, 1.5), (-1.5, -1.6, -1.5), 0.8, 0.8, 12.0, (1.0, 0.85, 0.7))
    rect_light(stage, "/World/Lights/fill", (-2.0, 1.5, 1.0), (2.0, -0.6, -1.0), 1.0, 0.6, 4.0, (0.6, 0.7, 1.0))
    rect_light(stage, "/World/Lights/rim", (0.0, 2.0, -2.0), (0.0, -1.1, 2.0), 0.6, 0.4, 10.0)
    camera(stage, (0, 1.2, 3.0), (0, 0.8, 0), 40.0)
    write_checker(OUT / CHECKER)
    return stage


SCENES = [shader_ball]


def main(names: list[str] | None = None) -> None:
    write_scenes(SCENES, names)


if __name__ == "__main__":
    main(sys.argv[1:])
