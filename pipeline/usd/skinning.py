"""UsdSkel skinned meshes: points evaluated with usd-core's own UsdSkel at every frame's time code.

Per frame: blend shapes at the frame's weights (with inbetweens), then skinning with the frame's
joint transforms, both as UsdSkel computes them (UsdSkel.BlendShapeQuery, then
UsdSkel.SkinningQuery.ComputeSkinnedPoints: linear blend or dual quaternion, as authored). The
IR carries the result as Mesh.points_per_frame in skeleton space, moved by the skeleton's
transform, so a skinned character is a deforming (moving) occluder.
"""

from __future__ import annotations

import numpy as np
from pxr import Usd, UsdSkel, Vt

from .stage import StageContext


def skinned_meshes(ctx: StageContext) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """mesh path -> (skinned points (F, N, 3) in skeleton space, the skeleton's to_world (F, 4, 4))."""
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
            to_world = ctx.to_world(skel_prim)
            for target in binding.GetSkinningTargets():
                path = str(target.GetPrim().GetPath())
                frames = _skinned_frames(ctx, query, target)
                if frames is None:
                    ctx.approximate(
                        "skinning failed",
                        path,
                        "UsdSkel could not skin the mesh: rendered in its rest pose",
                        "skel:skeleton",
                    )
                    continue
                out[path] = (frames, to_world)
    return out


def _skinned_frames(ctx: StageContext, query, target) -> np.ndarray | None:
    """(F, N, 3) skinned points at every frame, or None when UsdSkel cannot skin the mesh."""
    prim = target.GetPrim()
    rest = prim.GetAttribute("points").Get(ctx.t0)
    if rest is None:
        return None
    shapes = _BlendShapes(query, target) if target.HasBlendShapes() else None
    frames = np.empty((len(ctx.times), len(rest), 3))
    for f, t in enumerate(ctx.times):
        points = Vt.Vec3fArray(prim.GetAttribute("points").Get(t))
        if len(points) != len(rest):
            return None  # a changing point count: nothing to skin consistently
        if shapes is not None:
            shapes.apply(t, points)
        if not target.ComputeSkinnedPoints(query.ComputeSkinningTransforms(t), points, t):
            return None
        frames[f] = np.asarray(points, np.float64).reshape(-1, 3)
    return frames


class _BlendShapes:
    """A target's blend shapes (offsets and inbetweens, read once) applied at a time code's
    weights, in place, before skinning, as UsdSkel orders them."""

    def __init__(self, query, target):
        self.anim = query.GetAnimQuery()
        self.mapper = target.GetBlendShapeMapper()
        self.shapes = UsdSkel.BlendShapeQuery(UsdSkel.BindingAPI(target.GetPrim()))
        self.point_indices = self.shapes.ComputeBlendShapePointIndices()
        self.offsets = self.shapes.ComputeSubShapePointOffsets()

    def apply(self, time, points) -> None:
        weights = self.anim.ComputeBlendShapeWeights(time) if self.anim else None
        if weights is None or not len(weights):
            return  # no animation: the rest shape, exactly
        mapped = self.mapper.Remap(weights) if self.mapper else weights
        sub_weights, shape_indices, sub_indices = self.shapes.ComputeSubShapeWeights(mapped)
        self.shapes.ComputeDeformedPoints(
            sub_weights, shape_indices, sub_indices, self.point_indices, self.offsets, points
        )
