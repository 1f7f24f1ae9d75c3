// temporalPass: each pixel's canonical reservoir combined with the previous frame's stored
// reservoir at its reprojected position (temporal.comp). A row segment at a time: the pixels'
// candidates, then the targets they still need in one batch a frame's emitters (target_batch.h),
// then the combinations.
#include <algorithm>
#include <cmath>

#include "candidate_targets.h"
#include "passes.h"
#include "pixel_tiles.h"
#include "resampling.h"
#include "rng.h"
#include "target_batch.h"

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

// The batches of one row segment's missing targets, one per frame's emitters.
struct TemporalBatches {
  TargetBatch current, previous;
};

// The pixel's candidates: its canonical reservoir and its reprojected history (in `set`; false
// where there is none and out = the canonical reservoir). The targets the combination still
// needs go to the batches: the history's sample here, the canonical sample at the history's pixel.
bool temporalCandidates(const PassContext& ctx, const PreviousFrame& prev, const std::vector<Reservoir>& canonical,
                        int x, int y, TemporalBatches* batches, CandidateSet& set, Reservoir& out) {
  const GBuffer& G = ctx.cur.gbuffer;
  const RestirParams& P = ctx.params;
  const size_t i = size_t(y) * G.width + x;
  out = canonical[i];
  const Surface& s = G.surfaces[i];
  int qx, qy;
  if (!s.valid || prev.context == nullptr || !P.temporal.enableTemporal || !reproject(ctx, prev, s, qx, qy)) return false;
  Reservoir t = (*prev.stored)[size_t(qy) * G.width + qx];
  if (!t.finite()) return false;
  t.M = std::min(t.M, P.temporal.maxHistoryLength * std::max(canonical[i].M, 1.0f));
  t.age += 1;
  t.originX += float(x - qx);
  t.originY += float(y - qy);
  const Surface& ps = prev.context->gbuffer.at(qx, qy);
  set.reuseTargets = batches != nullptr;
  set.add(canonical[i], &s, &ctx.cur.emitters);
  set.add(t, &ps, &prev.context->emitters);
  if (batches == nullptr) return true;
  // combineReservoirs' p[1][0] and (all but 1/M) p[0][1], where it would evaluate them
  if (!set.reservoir[1].empty()) batches->current.add(&s, t.y, &set.pHatAtCanonical[1]);
  if (!set.reservoir[0].empty() && P.mis != MisMode::OneOverM)
    batches->previous.add(&ps, canonical[i].y, &set.canonicalPHatHere[1]);
  return true;
}

}  // namespace

void temporalPass(const PassContext& ctx, const PreviousFrame& prev, const std::vector<Reservoir>& canonical,
                  std::vector<Reservoir>& temporal) {
  const int W = ctx.cur.gbuffer.width;
  const bool batched = !scalarPasses() && prev.context != nullptr;
  const EmitterSet& previousEmitters = batched ? prev.context->emitters : ctx.cur.emitters;
  const EmitterTable currentTable(ctx.cur.emitters), previousTable(previousEmitters);
  forEachRowSegment(W, ctx.cur.gbuffer.height, [&](int x0, int x1, int y) {
    CandidateSet sets[kPixelTile];
    bool combine[kPixelTile];
    TemporalBatches batches{{ctx.cur.emitters, currentTable}, {previousEmitters, previousTable}};
    for (int x = x0; x < x1; ++x)
      combine[x - x0] = temporalCandidates(ctx, prev, canonical, x, y, batched ? &batches : nullptr, sets[x - x0],
                                           temporal[size_t(y) * W + x]);
    batches.current.flush();
    batches.previous.flush();
    for (int x = x0; x < x1; ++x) {
      if (!combine[x - x0]) continue;
      const uint32_t i = uint32_t(size_t(y) * W + x);
      Rng rng(ctx.seed, uint32_t(ctx.frame), i, Stream::Temporal);
      temporal[i] = combineReservoirs(sets[x - x0], ctx.params.mis, ctx.params.visibility.combine, rng);
    }
    return uint64_t(0);
  });
}

}  // namespace vr
