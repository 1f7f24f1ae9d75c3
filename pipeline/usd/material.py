"""A bound UsdShade.Material -> a `Look`: what the IR's two-sided Lambertian can take of it.

UsdPreviewSurface (or MaterialX's ND_UsdPreviewSurface) diffuseColor and emissiveColor as
constants, from a primvar (displayColor or a UsdPrimvarReader_float3), or from a UsdUVTexture
(pipeline.usd.texture). What the BRDF cannot express (opacity, metallic, clearcoat, specular
workflow, normal maps, displacement) is ignored and recorded; a material with no
UsdPreviewSurface reachable renders default grey, recorded per material.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pxr import UsdShade

from core.ir import SceneError

from .stage import StageContext
from .texture import texture_look

DEFAULT_ALBEDO = (0.18, 0.18, 0.18)  # UsdPreviewSurface's diffuseColor fallback
PREVIEW_IDS = ("UsdPreviewSurface", "ND_UsdPreviewSurface_surfaceshader")
# Inputs the Lambertian BRDF ignores when authored away from UsdPreviewSurface's default.
_IGNORED_INPUTS = {
    "opacity": 1.0,
    "metallic": 0.0,
    "clearcoat": 0.0,
    "useSpecularWorkflow": 0,
    "displacement": 0.0,
    "occlusion": 1.0,
}


@dataclass
class Look:
    albedo: np.ndarray  # (3,) constant albedo (x texture when textured)
    emission: np.ndarray  # (3,)
    albedo_primvar: str | None = None  # spatially varying albedo from this colour primvar
    texture: int | None = None  # index into StageContext.textures
    uv_primvar: str = "st"  # the texture's coordinates
    uv_from_reader: bool = True  # False: st was not wired to a primvar reader
    emission_texture: int | None = None  # emissiveColor from this texture (x emission, 1 then)
    emission_uv_primvar: str = "st"


def check_colour(prim_path: str, name: str, value, default) -> np.ndarray:
    rgb = np.array(default if value is None else value, dtype=np.float64).reshape(-1)
    if rgb.shape != (3,) or not np.all(np.isfinite(rgb)) or np.any(rgb < 0):
        raise SceneError(prim_path, name, f"colour {rgb.tolist()} must be 3 finite values >= 0")
    return rgb


def no_material_look() -> Look:
    """Hydra's fallback material: displayColor, else grey."""
    return Look(np.array(DEFAULT_ALBEDO), np.zeros(3), albedo_primvar="displayColor")


def material_look(ctx: StageContext, material: UsdShade.Material) -> Look:
    """Cached per material path: a material bound to many meshes is read once."""
    key = str(material.GetPath())
    cache = ctx.cache.setdefault("looks", {})
    if key not in cache:
        cache[key] = _read_material(ctx, material)
    return cache[key]


def _read_material(ctx: StageContext, material: UsdShade.Material) -> Look:
    mat_path = str(material.GetPath())
    check_acyclic(material)
    shader, _, _ = material.ComputeSurfaceSource()
    shader_id = shader.GetIdAttr().Get() if shader else None
    if shader_id not in PREVIEW_IDS:
        shader = _preview_surface_in(material)
    if not shader:
        what = (
            f"no UsdPreviewSurface reachable (surface {shader_id!r}): rendered as the default grey {DEFAULT_ALBEDO[0]}"
        )
        ctx.approximate("material without UsdPreviewSurface", mat_path, what, "outputs:surface")
        return Look(np.array(DEFAULT_ALBEDO), np.zeros(3))
    _record_ignored(ctx, shader)
    if material.GetDisplacementOutput() and material.GetDisplacementOutput().HasConnectedSource():
        ctx.approximate("displacement ignored", mat_path, "displacement is not rendered", "outputs:displacement")
    look = Look(np.array(DEFAULT_ALBEDO), np.zeros(3))
    _diffuse(ctx, shader, look)
    _emission(ctx, shader, look)
    return look


def check_acyclic(material: UsdShade.Material) -> None:
    """A shader network whose connections loop is broken data: SceneError naming the loop."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done

    def visit(prim, trail: list[str]) -> None:
        key = str(prim.GetPath())
        if state.get(key) == 2:
            return
        if state.get(key) == 1:
            loop = trail[trail.index(key) :] + [key]
            raise SceneError(key, None, f"material connection cycle: {' -> '.join(loop)}")
        state[key] = 1
        for inp in UsdShade.ConnectableAPI(prim).GetInputs():
            for source in inp.GetConnectedSources()[0]:
                src = source.source.GetPrim()
                if src == prim and source.sourceType == UsdShade.AttributeType.Input:
                    if source.sourceName == inp.GetBaseName():
                        raise SceneError(key, inp.GetFullName(), "connected to itself")
                    continue  # a node-graph/material interface input: not a loop
                if src != prim:
                    visit(src, trail + [key])
        state[key] = 2

    for output in material.GetOutputs():
        for source in output.GetConnectedSources()[0]:
            if source.source.GetPrim() != material.GetPrim():
                visit(source.source.GetPrim(), [str(material.GetPath())])


def _preview_surface_in(material: UsdShade.Material):
    """A UsdPreviewSurface inside the material's network when its universal surface is not one
    (e.g. a MaterialX or renderer-specific surface beside a preview one)."""
    from pxr import Usd

    for prim in Usd.PrimRange(material.GetPrim()):
        shader = UsdShade.Shader(prim)
        if shader and shader.GetIdAttr().Get() in PREVIEW_IDS:
            return shader
    return None


def _source(inp):
    """(source shader, output name) when `inp` is wired to another node, else None."""
    for attr in inp.GetValueProducingAttributes():
        if UsdShade.Output.IsOutput(attr):
            return UsdShade.Shader(attr.GetPrim()), attr.GetBaseName()
    return None


def _constant(ctx: StageContext, shader, name: str, default):
    inp = shader.GetInput(name)
    path = str(shader.GetPath())
    if not inp:
        return check_colour(path, f"inputs:{name}", None, default)
    attrs = inp.GetValueProducingAttributes()
    attr = attrs[0] if attrs else inp.GetAttr()
    return check_colour(path, f"inputs:{name}", ctx.value(attr.GetPrim(), attr), default)


def _diffuse(ctx: StageContext, shader, look: Look) -> None:
    path = str(shader.GetPath())
    inp = shader.GetInput("diffuseColor")
    src = _source(inp) if inp else None
    if src is None:
        look.albedo = _constant(ctx, shader, "diffuseColor", DEFAULT_ALBEDO)
        return
    node, output = src
    node_id = node.GetIdAttr().Get()
    if node_id == "UsdUVTexture":
        look.albedo = np.ones(3)
        look.texture, look.uv_primvar, look.uv_from_reader = texture_look(ctx, node, output)
        return
    if node_id in ("UsdPrimvarReader_float3", "UsdPrimvarReader_color3"):
        varname = node.GetInput("varname")
        look.albedo_primvar = str(varname.Get()) if varname and varname.Get() else "displayColor"
        look.albedo = _constant(ctx, node, "fallback", DEFAULT_ALBEDO)
        return
    ctx.approximate(
        "shader network",
        path,
        "diffuseColor wired to an unsupported node: rendered with the node's fallback / UsdPreviewSurface's default",
        "inputs:diffuseColor",
    )
    look.albedo = np.array(DEFAULT_ALBEDO)


def _emission(ctx: StageContext, shader, look: Look) -> None:
    """look.emission, and look.emission_texture for a UsdUVTexture (a textured emitter: the
    constant is then 1 and the texels are the radiance)."""
    path = str(shader.GetPath())
    inp = shader.GetInput("emissiveColor")
    src = _source(inp) if inp else None
    if src is None:
        look.emission = _constant(ctx, shader, "emissiveColor", (0.0, 0.0, 0.0))
        return
    node, output = src
    if node.GetIdAttr().Get() == "UsdUVTexture":
        look.emission_texture, look.emission_uv_primvar, _ = texture_look(ctx, node, output)
        pixels = ctx.textures[look.emission_texture].pixels
        if np.any(pixels < 0):
            raise SceneError(path, "inputs:emissiveColor", "an emissive texture's texels must be >= 0")
        look.emission = np.ones(3)
        return
    ctx.approximate(
        "shader network", path, "emissiveColor wired to an unsupported node: not emissive", "inputs:emissiveColor"
    )
    look.emission = np.zeros(3)


def _record_ignored(ctx: StageContext, shader) -> None:
    path = str(shader.GetPath())
    for name, default in _IGNORED_INPUTS.items():
        inp = shader.GetInput(name)
        if not inp:
            continue
        if _source(inp) is not None:
            differs = True
        else:
            attr = inp.GetAttr()
            value = ctx.value(shader.GetPrim(), attr) if attr.HasAuthoredValue() else None
            differs = value is not None and float(value) != float(default)
        if differs:
            kind = "opacity ignored" if name == "opacity" else f"{name} ignored"
            ctx.approximate(kind, path, f"inputs:{name} is not rendered (two-sided Lambertian BRDF)", f"inputs:{name}")
    normal = shader.GetInput("normal")
    if normal and _source(normal) is not None:
        ctx.approximate("normal map ignored", path, "normal maps are not rendered (geometric normals)", "inputs:normal")
