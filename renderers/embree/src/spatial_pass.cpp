// spatialPass: each pixel's temporal reservoir combined with k neighbours' within a radius,
// tracing a neighbour's visibility afresh where the ray schedule says so (spatial.comp).
#include <cmath>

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

// The pixel's temporal reservoir combined with its accepted neighbours'; returns the rays traced.
uint64_t spatialPixel(const PassContext& ctx, const std::vector<Reservoir>& temporal, int x, int y,
                      Reservoir& out) {
  const GBuffer& G = ctx.cur.gbuffer;
  const RestirParams& P = ctx.params;
  const int W = G.width, H = G.height;
  const size_t i = size_t(y) * W + x;
  out = temporal[i];
  const Surface& s = G.surfaces[i];
  if (!s.valid || P.spatial.numSpatialSamples == 0) return 0;
  const bool traceSpatial = P.visibility.combine != VisibilityCombine::None;
  uint64_t rays = 0;
  Rng rng(ctx.seed, uint32_t(ctx.frame), uint32_t(i), Stream::Spatial);
  Rng schedule(ctx.seed, uint32_t(ctx.frame), uint32_t(i), Stream::Schedule);
  CandidateSet set;
  set.reuseTargets = !scalarPasses();
  set.add(temporal[i], &s, &ctx.cur.emitters);
  for (int k = 0; k < P.spatial.numSpatialSamples; ++k) {
    float radius = P.spatial.samplingRadius * std::sqrt(rng.next()), phi = 2 * kPi * rng.next();
    float uSchedule = schedule.next();
    int nx = x + int(std::lround(radius * std::cos(phi))), ny = y + int(std::lround(radius * std::sin(phi)));
    if ((nx == x && ny == y) || nx < 0 || ny < 0 || nx >= W || ny >= H) continue;
    const Surface& ns = G.at(nx, ny);
    if (!similarSurface(s, ns, P.spatial.normalThreshold, P.spatial.depthThreshold)) continue;
    Reservoir r = temporal[size_t(ny) * W + nx];
    float pHatHere = -1;   // the neighbour's sample at this pixel, once a fresh ray evaluated it
    if (traceSpatial && !r.empty() && spatialNeedsRay(P.visibility, r, x, y, uSchedule)) {
      LightContribution c = ctx.cur.emitters.evaluate(s, r.y);
      traceVisibility(r, s, c, ctx.tracer, x, y, rays);
      pHatHere = c.pHat;
    }
    set.add(r, &ns, &ctx.cur.emitters, pHatHere);
  }
  if (set.count > 1) out = combineReservoirs(set, P.mis, P.visibility.combine, rng);
  return rays;
}

}  // namespace

uint64_t spatialPass(const PassContext& ctx, const std::vector<Reservoir>& temporal, std::vector<Reservoir>& spatial) {
  const int W = ctx.cur.gbuffer.width;
  return forEachPixelTiled(W, ctx.cur.gbuffer.height, [&](int x, int y) {
    return spatialPixel(ctx, temporal, x, y, spatial[size_t(y) * W + x]);
  });
}

}  // namespace vr
