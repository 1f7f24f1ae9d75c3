// temporalPass: each pixel's canonical reservoir combined with the previous frame's stored
// reservoir at its reprojected position (temporal.comp).
#include <algorithm>
#include <cmath>

#include "passes.h"
#include "pixel_tiles.h"
#include "resampling.h"
#include "rng.h"

namespace vr {
namespace {

// Reprojects with object motion (the hit's local point at the previous frame's transform) and
// camera motion (the previous camera); false on disocclusion or off screen. (qx, qy) is the pixel.
bool reproject(const PassContext& ctx, const PreviousFrame& prev, const Surface& s, int& qx, int& qy) {
  const TemporalParams& P = ctx.params.temporal;
  const FrameContext& pf = *prev.context;
  Vec3 xPrev = ctx.scene.objectToWorld(size_t(s.mesh), prev.stageFrame).point(s.localPosition);
  float ppx, ppy, depth;
  if (!pf.camera.project(xPrev, ppx, ppy, depth)) return false;
  qx = int(std::floor(ppx));
  qy = int(std::floor(ppy));
  if (qx < 0 || qy < 0 || qx >= pf.gbuffer.width || qy >= pf.gbuffer.height) return false;
  const Surface& ps = pf.gbuffer.at(qx, qy);
  return ps.valid && ps.mesh == s.mesh && dot(ps.normal, s.normal) >= P.normalThreshold &&
         std::fabs(depth - ps.viewDepth) <= P.depthThreshold * ps.viewDepth;
}

// The pixel's canonical reservoir combined with its reprojected history.
void temporalPixel(const PassContext& ctx, const PreviousFrame& prev, const std::vector<Reservoir>& canonical,
                   int x, int y, Reservoir& out) {
  const GBuffer& G = ctx.cur.gbuffer;
  const RestirParams& P = ctx.params;
  const size_t i = size_t(y) * G.width + x;
  out = canonical[i];
  const Surface& s = G.surfaces[i];
  int qx, qy;
  if (!s.valid || prev.context == nullptr || !P.temporal.enableTemporal || !reproject(ctx, prev, s, qx, qy)) return;
  Reservoir t = (*prev.stored)[size_t(qy) * G.width + qx];
  if (!t.finite()) return;
  t.M = std::min(t.M, P.temporal.maxHistoryLength * std::max(canonical[i].M, 1.0f));
  t.age += 1;
  t.originX += float(x - qx);
  t.originY += float(y - qy);
  Rng rng(ctx.seed, uint32_t(ctx.frame), uint32_t(i), Stream::Temporal);
  CandidateSet set;
  set.reuseTargets = !scalarPasses();
  set.add(canonical[i], &s, &ctx.cur.emitters);
  set.add(t, &prev.context->gbuffer.at(qx, qy), &prev.context->emitters);
  out = combineReservoirs(set, P.mis, P.visibility.combine, rng);
}

}  // namespace

void temporalPass(const PassContext& ctx, const PreviousFrame& prev, const std::vector<Reservoir>& canonical,
                  std::vector<Reservoir>& temporal) {
  const int W = ctx.cur.gbuffer.width;
  forEachPixelTiled(W, ctx.cur.gbuffer.height, [&](int x, int y) {
    temporalPixel(ctx, prev, canonical, x, y, temporal[size_t(y) * W + x]);
    return uint64_t(0);
  });
}

}  // namespace vr
