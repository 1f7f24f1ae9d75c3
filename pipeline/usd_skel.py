"""UsdSkel skinned meshes: points evaluated with usd-core's own UsdSkel at the first frame.

The IR moves meshes by rigid transforms only, so a skinned mesh is posed once (frame 0: blend
shapes, then linear blend skinning, as UsdSkel computes them) and recorded.
"""

from __future__ import annotations

import numpy as np
from pxr import Usd, UsdSkel

from .usd_stage import StageContext


def skinned_meshes(ctx: StageContext) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """mesh path -> (skinned points (N, 3) in skeleton space, the skeleton's to_world (F, 4, 4))."""
    out: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    roots = [p for p in ctx.stage.Traverse(Usd.TraverseInstanceProxies()) if p.IsA(UsdSkel.Root)]
    if not roots:
        return out
    cache = UsdSkel.Cache()
    for root_prim in roots:
        root = UsdSkel.Root(root_prim)
        cache.Populate(root, Usd.TraverseInstanceProxies())
        for binding in cache.ComputeSkelBindings(root, Usd.TraverseInstanceProxies()):
            skel_prim = binding.GetSkeleton().GetPrim()
            query = cache.GetSkelQuery(binding.GetSkeleton())
            xforms = query.ComputeSkinningTransforms(ctx.t0)
            to_world = ctx.to_world(skel_prim)
            for target in binding.GetSkinningTargets():
                prim = target.GetPrim()
                path = str(prim.GetPath())
                points = prim.GetAttribute("points").Get(ctx.t0)
                if points is not None and target.HasBlendShapes():
                    _apply_blend_shapes(ctx, query, target, points)
                if points is None or not target.ComputeSkinnedPoints(xforms, points, ctx.t0):
                    ctx.approximate(
                        "skinning failed",
                        path,
                        "UsdSkel could not skin the mesh: rendered in its rest pose",
                        "skel:skeleton",
                    )
                    continue
                ctx.approximate(
                    "skinned mesh", path, "skinning evaluated at frame 0; deformation not animated", "skel:skeleton"
                )
                out[path] = (np.array(points, np.float64).reshape(-1, 3), to_world)
    return out


def _apply_blend_shapes(ctx: StageContext, query, target, points) -> None:
    """Blend shape offsets (and inbetweens) at the first frame's weights, in place, before
    skinning, as UsdSkel orders them."""
    path = str(target.GetPrim().GetPath())
    anim = query.GetAnimQuery()
    weights = anim.ComputeBlendShapeWeights(ctx.t0) if anim else None
    if weights is None or not len(weights):
        return  # no animation: the rest shape, exactly
    mapped = target.GetBlendShapeMapper().Remap(weights) if target.GetBlendShapeMapper() else weights
    shapes = UsdSkel.BlendShapeQuery(UsdSkel.BindingAPI(target.GetPrim()))
    sub_weights, shape_indices, sub_indices = shapes.ComputeSubShapeWeights(mapped)
    shapes.ComputeDeformedPoints(
        sub_weights,
        shape_indices,
        sub_indices,
        shapes.ComputeBlendShapePointIndices(),
        shapes.ComputeSubShapePointOffsets(),
        points,
    )
    ctx.approximate(
        "blend shapes", path, "blend shapes evaluated at frame 0; deformation not animated", "skel:blendShapes"
    )
