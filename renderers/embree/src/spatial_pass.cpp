// spatialPass: each pixel's temporal reservoir combined with k neighbours' within a radius,
// tracing a neighbour's visibility afresh where the ray schedule says so (spatial.comp).
#include <cmath>
#include <vector>

#include "passes.h"
#include "pixel_tiles.h"
#include "resampling.h"
#include "rng.h"

namespace vr {
namespace {

// RTXDI's neighbour test: same surface within a normal and a relative view-depth threshold.
bool similarSurface(const Surface& a, const Surface& b, float normalThreshold, float depthThreshold) {
  return a.valid && b.valid && dot(a.normal, b.normal) >= normalThreshold &&
         std::fabs(a.viewDepth - b.viewDepth) <= depthThreshold * a.viewDepth;
}

bool spatialNeedsRay(const VisibilityReuseParams& vis, const Reservoir& r, int px, int py, float uSchedule) {
  switch (vis.schedule) {
    case RaySchedule::Spatial: return true;
    case RaySchedule::Fraction: return uSchedule < vis.spatialFraction;
    case RaySchedule::Age: {
      // RTXDI: reuse a stored value while 0 < age <= max_age and it travelled < max_distance.
      float dx = r.originX - float(px), dy = r.originY - float(py);
      bool reusable = r.age > 0 && r.age <= vis.maxAge && std::sqrt(dx * dx + dy * dy) < vis.maxDistance;
      return !reusable;
    }
  }
  return true;
}

// A pixel's neighbour draws, made one row segment ahead of their use so that the neighbours'
// surfaces and reservoirs (anywhere within the radius: a cache miss each, half the pass's own
// time when fetched where drawn) are prefetched while the segment's other pixels run.
struct NeighbourDraws {
  Rng rng{0, 0, 0, Stream::Spatial};   // the pixel's spatial stream after the draws (selection next)
  bool active = false;                 // a valid surface with k > 0
  int nx[kMaxSpatialSamples], ny[kMaxSpatialSamples];
  bool inImage[kMaxSpatialSamples];    // not the pixel itself, inside the image
  float uSchedule[kMaxSpatialSamples];
};

void prefetchBytes(const void* p, size_t bytes) {
  const char* c = static_cast<const char*>(p);
  __builtin_prefetch(c);
  __builtin_prefetch(c + bytes - 1);
}

void drawNeighbours(const PassContext& ctx, const std::vector<Reservoir>& temporal, int x, int y, NeighbourDraws& d) {
  const GBuffer& G = ctx.cur.gbuffer;
  const RestirParams& P = ctx.params;
  const int W = G.width, H = G.height;
  const size_t i = size_t(y) * W + x;
  d.active = G.surfaces[i].valid && P.spatial.numSpatialSamples > 0;
  if (!d.active) return;
  d.rng = Rng(ctx.seed, uint32_t(ctx.frame), uint32_t(i), Stream::Spatial);
  Rng schedule(ctx.seed, uint32_t(ctx.frame), uint32_t(i), Stream::Schedule);
  for (int k = 0; k < P.spatial.numSpatialSamples; ++k) {
    float radius = P.spatial.samplingRadius * std::sqrt(d.rng.next()), phi = 2 * kPi * d.rng.next();
    d.uSchedule[k] = schedule.next();
    int nx = x + int(std::lround(radius * std::cos(phi))), ny = y + int(std::lround(radius * std::sin(phi)));
    d.nx[k] = nx;
    d.ny[k] = ny;
    d.inImage[k] = !((nx == x && ny == y) || nx < 0 || ny < 0 || nx >= W || ny >= H);
    if (!d.inImage[k]) continue;
    const size_t n = size_t(ny) * W + nx;
    prefetchBytes(&G.surfaces[n], sizeof(Surface));
    prefetchBytes(&temporal[n], sizeof(Reservoir));
  }
}

// A row segment's candidate sets, built before its neighbours' fresh rays are traced together.
struct SegmentSets {
  CandidateSet set[kPixelTile];
  ShadowRays rays;
  struct Pending {   // a neighbour candidate whose visibility the queued ray gives
    int pixel, candidate, ray;
    LightContribution contribution;
  };
  std::vector<Pending> pending;
};

// The pixel's temporal reservoir and its accepted neighbours' as a candidate set, each
// neighbour's fresh ray queued where the schedule asks for one.
void gatherCandidates(const PassContext& ctx, const std::vector<Reservoir>& temporal, int x, int y,
                      const NeighbourDraws& d, int slot, SegmentSets& seg) {
  const GBuffer& G = ctx.cur.gbuffer;
  const RestirParams& P = ctx.params;
  const int W = G.width;
  const size_t i = size_t(y) * W + x;
  const Surface& s = G.surfaces[i];
  CandidateSet& set = seg.set[slot];
  set.count = 0;
  if (!d.active) return;
  const bool traceSpatial = P.visibility.combine != VisibilityCombine::None;
  set.reuseTargets = !scalarPasses();
  set.add(temporal[i], &s, &ctx.cur.emitters);
  for (int k = 0; k < P.spatial.numSpatialSamples; ++k) {
    if (!d.inImage[k]) continue;
    const int nx = d.nx[k], ny = d.ny[k];
    const Surface& ns = G.at(nx, ny);
    if (!similarSurface(s, ns, P.spatial.normalThreshold, P.spatial.depthThreshold)) continue;
    const Reservoir& r = temporal[size_t(ny) * W + nx];
    float pHatHere = -1;   // the neighbour's sample at this pixel, once a fresh ray evaluated it
    const bool fresh = traceSpatial && !r.empty() && spatialNeedsRay(P.visibility, r, x, y, d.uSchedule[k]);
    LightContribution c;
    if (fresh) {
      c = ctx.cur.emitters.evaluate(s, r.y);
      pHatHere = c.pHat;
      seg.pending.push_back({slot, set.count, queueVisibility(seg.rays, s, c), c});
    }
    set.add(r, &ns, &ctx.cur.emitters, pHatHere);
  }
}

// A row segment [x0, x1): candidate sets, their fresh rays traced together, then each pixel's
// combination. Returns the rays traced.
uint64_t spatialSegment(const PassContext& ctx, const std::vector<Reservoir>& temporal, int x0, int x1, int y,
                        NeighbourDraws* draws, SegmentSets& seg, std::vector<Reservoir>& spatial) {
  const RestirParams& P = ctx.params;
  const int W = ctx.cur.gbuffer.width;
  seg.rays.clear();
  seg.pending.clear();
  for (int x = x0; x < x1; ++x) gatherCandidates(ctx, temporal, x, y, draws[x - x0], x - x0, seg);
  seg.rays.trace(ctx.tracer);
  for (const SegmentSets::Pending& p : seg.pending)
    setVisibility(seg.set[p.pixel].reservoir[p.candidate], p.contribution, answered(seg.rays, p.ray), x0 + p.pixel, y);
  for (int x = x0; x < x1; ++x) {
    const size_t i = size_t(y) * W + x;
    const CandidateSet& set = seg.set[x - x0];
    spatial[i] = set.count > 1 ? combineReservoirs(set, P.mis, P.visibility.combine, draws[x - x0].rng) : temporal[i];
  }
  return uint64_t(seg.rays.size());
}

}  // namespace

uint64_t spatialPass(const PassContext& ctx, const std::vector<Reservoir>& temporal, std::vector<Reservoir>& spatial) {
  const int W = ctx.cur.gbuffer.width;
  return forEachRowSegmentTiled(W, ctx.cur.gbuffer.height, [&](int x0, int x1, int y) {
    thread_local SegmentSets seg;   // 40 KB of candidate sets: one per thread, not per segment
    NeighbourDraws draws[kPixelTile];
    for (int x = x0; x < x1; ++x) drawNeighbours(ctx, temporal, x, y, draws[x - x0]);
    return spatialSegment(ctx, temporal, x0, x1, y, draws, seg, spatial);
  });
}

}  // namespace vr
