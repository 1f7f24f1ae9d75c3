// temporalPass: each pixel's canonical reservoir combined with the previous frame's stored
// reservoir at its reprojected position (temporal.comp).
#include <algorithm>
#include <cmath>

#include "passes.h"
#include "resampling.h"
#include "rng.h"

namespace vr {
namespace {

// Reprojects with object motion (the hit's local point at the previous frame's transform) and
// camera motion (the previous camera); false on disocclusion or off screen. (qx, qy) is the pixel.
bool reproject(const PassContext& ctx, const PreviousFrame& prev, const Surface& s, int& qx, int& qy) {
  const TemporalParams& P = ctx.params.temporal;
  const FrameContext& pf = *prev.context;
  Vec3 xPrev = ctx.scene.meshes[s.mesh].toWorld[prev.stageFrame].point(s.localPosition);
  float ppx, ppy, depth;
  if (!pf.camera.project(xPrev, ppx, ppy, depth)) return false;
  qx = int(std::floor(ppx));
  qy = int(std::floor(ppy));
  if (qx < 0 || qy < 0 || qx >= pf.gbuffer.width || qy >= pf.gbuffer.height) return false;
  const Surface& ps = pf.gbuffer.at(qx, qy);
  return ps.valid && ps.mesh == s.mesh && dot(ps.normal, s.normal) >= P.normalThreshold &&
         std::fabs(depth - ps.viewDepth) <= P.depthThreshold * ps.viewDepth;
}

}  // namespace

void temporalPass(const PassContext& ctx, const PreviousFrame& prev, const std::vector<Reservoir>& canonical,
                  std::vector<Reservoir>& temporal) {
  const GBuffer& G = ctx.cur.gbuffer;
  const RestirParams& P = ctx.params;
  const int W = G.width, H = G.height;
  const bool useTemporal = prev.context != nullptr && P.temporal.enableTemporal;
#pragma omp parallel for schedule(dynamic, 4)
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      size_t i = size_t(y) * W + x;
      temporal[i] = canonical[i];
      const Surface& s = G.surfaces[i];
      int qx, qy;
      if (!s.valid || !useTemporal || !reproject(ctx, prev, s, qx, qy)) continue;
      Reservoir t = (*prev.stored)[size_t(qy) * W + qx];
      if (!t.finite()) continue;
      t.M = std::min(t.M, P.temporal.maxHistoryLength * std::max(canonical[i].M, 1.0f));
      t.age += 1;
      t.originX += float(x - qx);
      t.originY += float(y - qy);
      Rng rng(ctx.seed, uint32_t(ctx.frame), uint32_t(i), Stream::Temporal);
      CandidateSet set;
      set.add(canonical[i], &s, &ctx.cur.emitters);
      set.add(t, &prev.context->gbuffer.at(qx, qy), &prev.context->emitters);
      temporal[i] = combineReservoirs(set, P.mis, P.visibility.combine, rng);
    }
}

}  // namespace vr
