// spatialPass: each pixel's temporal reservoir combined with k neighbours' within a radius,
// tracing a neighbour's visibility afresh where the ray schedule says so (spatial.comp). A row
// segment at a time: neighbour draws, candidates, one batch of the targets and rays' contributions
// they still need (target_batch.h), the rays, then the combinations.
#include <cmath>

#include "candidate_targets.h"
#include "passes.h"
#include "pixel_tiles.h"
#include "resampling.h"
#include "rng.h"
#include "target_batch.h"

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

// int(std::lround(v)), rounding half away from zero, without libm's call (two a neighbour): the
// truncation t and v - t are exact in float for |v| < 2^31 (v - t is v's fractional part).
inline int roundHalfAway(float v) {
  if (!(std::fabs(v) < 2147483520.0f)) return int(std::lround(v));   // outside int: libm's
  const int t = int(v);
  const float f = v - float(t);
  return t + int(f >= 0.5f) - int(f <= -0.5f);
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
    int nx = x + roundHalfAway(radius * std::cos(phi)), ny = y + roundHalfAway(radius * std::sin(phi));
    d.nx[k] = nx;
    d.ny[k] = ny;
    d.inImage[k] = !((nx == x && ny == y) || nx < 0 || ny < 0 || nx >= W || ny >= H);
    if (!d.inImage[k]) continue;
    const size_t n = size_t(ny) * W + nx;
    prefetchBytes(&G.surfaces[n], sizeof(Surface));
    prefetchBytes(&temporal[n], sizeof(Reservoir));
  }
}

// A neighbour's fresh shadow ray, traced once its sample's contribution at the pixel is known.
struct PendingRay {
  int pixel, candidate;   // the segment's pixel and its candidate-set entry
  // Unconstructed (as CandidateSet's reservoirs): zeroing a segment's 512 of them cost more than
  // the rays' batch saved. The rays' batch writes it before traceSpatialRays reads it.
  union {
    LightContribution contribution;
  };
  PendingRay() {}
};

// One row segment's batched work: the targets the combinations still need, and the rays.
struct SpatialBatches {
  TargetBatch targets, rays;
  PendingRay pending[kPixelTile * kMaxSpatialSamples];
  int pendingRays = 0;
  SpatialBatches(const EmitterSet& emitters, const EmitterTable& table)
      : targets(emitters, table), rays(emitters, table, true) {}
};

// The pixel's temporal reservoir and its accepted neighbours' (in `set`). Unbatched (scalar
// passes), a neighbour's ray is traced here; batched, it waits in `b` with its contribution, and
// the targets the combination still needs go to b->targets: a neighbour's sample here (no fresh
// ray), the pixel's at the neighbour. Returns the rays traced here.
uint64_t spatialCandidates(const PassContext& ctx, const std::vector<Reservoir>& temporal, int x, int x0, int y,
                           NeighbourDraws& d, SpatialBatches* b, CandidateSet& set, Reservoir& out) {
  const GBuffer& G = ctx.cur.gbuffer;
  const RestirParams& P = ctx.params;
  const int W = G.width;
  const size_t i = size_t(y) * W + x;
  out = temporal[i];
  const Surface& s = G.surfaces[i];
  if (!d.active) return 0;
  const bool traceSpatial = P.visibility.combine != VisibilityCombine::None;
  const bool canonicalInNeighbours = b && !temporal[i].empty() && P.mis != MisMode::OneOverM;
  uint64_t rays = 0;
  set.reuseTargets = !scalarPasses();
  set.add(temporal[i], &s, &ctx.cur.emitters);
  for (int k = 0; k < P.spatial.numSpatialSamples; ++k) {
    if (!d.inImage[k]) continue;
    const int nx = d.nx[k], ny = d.ny[k];
    const Surface& ns = G.at(nx, ny);
    if (!similarSurface(s, ns, P.spatial.normalThreshold, P.spatial.depthThreshold)) continue;
    const Reservoir& r = temporal[size_t(ny) * W + nx];
    const int j = set.count;
    set.add(r, &ns, &ctx.cur.emitters);
    const bool traced = traceSpatial && !r.empty() && spatialNeedsRay(P.visibility, r, x, y, d.uSchedule[k]);
    if (traced && b == nullptr) {   // the neighbour's sample at this pixel, evaluated for its fresh ray
      LightContribution c = ctx.cur.emitters.evaluate(s, r.y);
      traceVisibility(set.reservoir[j], s, c, ctx.tracer, x, y, rays);
      set.pHatAtCanonical[j] = c.pHat;
    }
    if (b == nullptr) continue;
    // combineReservoirs' p[j][0] and (all but 1/M) p[0][j], where it would evaluate them
    if (traced) {
      PendingRay& ray = b->pending[b->pendingRays++];
      ray.pixel = x - x0;
      ray.candidate = j;
      b->rays.add(&s, r.y, &set.pHatAtCanonical[j], &ray.contribution);
    } else if (!set.reservoir[j].empty()) {
      b->targets.add(&s, r.y, &set.pHatAtCanonical[j]);
    }
    if (canonicalInNeighbours) b->targets.add(&ns, temporal[i].y, &set.canonicalPHatHere[j]);
  }
  return rays;
}

// The segment's pending rays, after their batch: each neighbour's vbar (and C) become exact here.
uint64_t traceSpatialRays(const PassContext& ctx, int x0, int y, SpatialBatches& b, CandidateSet* sets) {
  uint64_t rays = 0;
  b.rays.flush();
  const int W = ctx.cur.gbuffer.width;
  for (int k = 0; k < b.pendingRays; ++k) {
    const PendingRay& ray = b.pending[k];
    const int x = x0 + ray.pixel;
    traceVisibility(sets[ray.pixel].reservoir[ray.candidate], ctx.cur.gbuffer.surfaces[size_t(y) * W + x],
                    ray.contribution, ctx.tracer, x, y, rays);
  }
  b.pendingRays = 0;
  return rays;
}

}  // namespace

uint64_t spatialPass(const PassContext& ctx, const std::vector<Reservoir>& temporal, std::vector<Reservoir>& spatial) {
  const int W = ctx.cur.gbuffer.width;
  const EmitterTable table(ctx.cur.emitters);
  const bool batched = !scalarPasses();
  return forEachRowSegmentTiled(W, ctx.cur.gbuffer.height, [&](int x0, int x1, int y) {
    NeighbourDraws draws[kPixelTile];
    CandidateSet sets[kPixelTile];
    SpatialBatches batches(ctx.cur.emitters, table);
    uint64_t rays = 0;
    for (int x = x0; x < x1; ++x) drawNeighbours(ctx, temporal, x, y, draws[x - x0]);
    for (int x = x0; x < x1; ++x)
      rays += spatialCandidates(ctx, temporal, x, x0, y, draws[x - x0], batched ? &batches : nullptr, sets[x - x0],
                                spatial[size_t(y) * W + x]);
    batches.targets.flush();
    rays += traceSpatialRays(ctx, x0, y, batches, sets);
    for (int x = x0; x < x1; ++x)
      if (sets[x - x0].count > 1)
        spatial[size_t(y) * W + x] = combineReservoirs(sets[x - x0], ctx.params.mis, ctx.params.visibility.combine, draws[x - x0].rng);
    return rays;
  });
}

}  // namespace vr
