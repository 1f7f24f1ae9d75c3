// shadePass: the pixel's colour from its final reservoir (shade.comp), and the shadow-ray
// helpers the passes share: traceVisibility and the raw-ray baseline.
#include <algorithm>
#include <chrono>

#include "passes.h"
#include "rng.h"
#include "shadow_rays.h"

namespace vr {

void traceVisibility(Reservoir& r, const Surface& s, const EmitterSet& emitters, const Tracer& tracer,
                     int px, int py, uint64_t& rays) {
  traceVisibility(r, s, emitters.evaluate(s, r.y), tracer, px, py, rays);
}

void traceVisibility(Reservoir& r, const Surface& s, const LightContribution& c, const Tracer& tracer, int px,
                     int py, uint64_t& rays) {
  bool v = false;
  if (c.pHat > 0) {
    ++rays;
    v = tracer.visible(s.position, s.normal, c.toLight, c.distance);
  }
  setVisibility(r, c, v, px, py);
}

int queueVisibility(ShadowRays& rays, const Surface& s, const LightContribution& c) {
  return c.pHat > 0 ? rays.add(s.position, s.normal, c.toLight, c.distance) : -1;
}

void setVisibility(Reservoir& r, const LightContribution& c, bool v, int px, int py) {
  r.vbar = v ? 1.0f : 0.0f;
  r.C = v ? c.f / c.pHat : Vec3();
  r.age = 0;
  r.originX = float(px);
  r.originY = float(py);
}

namespace {

void writePixel(FrameImage& img, size_t i, Vec3 color, const Reservoir& r) {
  img.rgb[3 * i] = color.x;
  img.rgb[3 * i + 1] = color.y;
  img.rgb[3 * i + 2] = color.z;
  img.vbar[i] = r.vbar;
  img.weight[i] = r.W;
  img.confidence[i] = r.M;
}

// A row of a method that traces the final visibility: its contributions first and their rays
// queued, the rays traced together, then the colours. Returns the rays traced.
struct ShadeRow {
  ShadowRays rays;
  std::vector<LightContribution> contribution;
  std::vector<int> ray;
};

uint64_t shadeRowBatched(const PassContext& ctx, std::vector<Reservoir>& final, FrameImage& img, int y, ShadeRow& row) {
  const GBuffer& G = ctx.cur.gbuffer;
  const int W = G.width;
  row.contribution.resize(size_t(W));
  row.ray.assign(size_t(W), -1);
  row.rays.clear();
  for (int x = 0; x < W; ++x) {
    const size_t i = size_t(y) * W + x;
    const Surface& s = G.surfaces[i];
    if (!s.valid || final[i].empty()) continue;
    row.contribution[size_t(x)] = ctx.cur.emitters.evaluate(s, final[i].y);
    row.ray[size_t(x)] = queueVisibility(row.rays, s, row.contribution[size_t(x)]);
  }
  row.rays.trace(ctx.tracer);
  for (int x = 0; x < W; ++x) {
    const size_t i = size_t(y) * W + x;
    const Surface& s = G.surfaces[i];
    Reservoir& r = final[i];
    Vec3 color = s.emission;
    if (s.valid && !r.empty()) {
      const LightContribution& c = row.contribution[size_t(x)];
      setVisibility(r, c, answered(row.rays, row.ray[size_t(x)]), x, y);
      color += c.f * (r.W * r.vbar);
    }
    writePixel(img, i, color, r);
  }
  return uint64_t(row.rays.size());
}

}  // namespace

uint64_t shadePass(const PassContext& ctx, std::vector<Reservoir>& final, FrameImage& img) {
  const GBuffer& G = ctx.cur.gbuffer;
  const VisibilityReuseParams& P = ctx.params.visibility;
  const int W = G.width, H = G.height;
  uint64_t rays = 0;
  if (P.traceFinalVisibility && !scalarPasses()) {
#pragma omp parallel reduction(+ : rays)
    {
      ShadeRow row;   // one per thread
#pragma omp for schedule(dynamic, 4)
      for (int y = 0; y < H; ++y) rays += shadeRowBatched(ctx, final, img, y, row);
    }
    return rays;
  }
#pragma omp parallel for schedule(dynamic, 4) reduction(+ : rays)
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      size_t i = size_t(y) * W + x;
      const Surface& s = G.surfaces[i];
      Reservoir& r = final[i];
      Vec3 color = s.emission;
      if (s.valid && !r.empty()) {
        LightContribution c = ctx.cur.emitters.evaluate(s, r.y);
        if (P.traceFinalVisibility) {   // the scalar loops (the batched ones are above)
          traceVisibility(r, s, ctx.cur.emitters, ctx.tracer, x, y, rays);
          color += c.f * (r.W * r.vbar);
        } else if (P.carryRgb) {
          color += r.C * (c.pHat * r.W);    // p_hat(X) W_X C = sum_i w_i Vbar_i c_i
        } else {
          color += c.f * (r.W * r.vbar);    // wyman2021: selected V; tokuyoshi2024: WIS Vbar
        }
      }
      writePixel(img, i, color, r);
    }
  return rays;
}

double timeRawRays(const GBuffer& g, const EmitterSet& emitters, const Tracer& tracer, uint64_t count,
                   uint32_t seed, int frame) {
  std::vector<int> valid;
  for (size_t i = 0; i < g.surfaces.size(); ++i)
    if (g.surfaces[i].valid) valid.push_back(int(i));
  if (valid.empty() || count == 0 || emitters.size() == 0) return 0;
  auto start = std::chrono::steady_clock::now();
  // In batches of consecutive G-buffer points, traced as the passes trace theirs (ShadowRays).
  const long long n = (long long)count, batch = 64;
  long long hits = 0;
#pragma omp parallel reduction(+ : hits)
  {
    ShadowRays rays;
#pragma omp for schedule(static)
    for (long long j0 = 0; j0 < n; j0 += batch) {
      rays.clear();
      for (long long j = j0; j < std::min(n, j0 + batch); ++j) {
        const Surface& s = g.surfaces[valid[j % valid.size()]];
        Rng rng(seed, uint32_t(frame), uint32_t(j), Stream::RawBench);
        float u0 = rng.next(), u1 = rng.next(), u2 = rng.next();   // sequenced, unlike call arguments
        LightSample y = emitters.sample(u0, u1, u2);
        LightContribution c = emitters.evaluate(s, y);
        Vec3 dir = c.pHat > 0 ? c.toLight : s.normal;
        float dist = c.pHat > 0 ? c.distance : 1.0f;
        rays.add(s.position, s.normal, dir, dist);
      }
      rays.trace(tracer);
      for (int k = 0; k < rays.size(); ++k) hits += rays.visible(k) ? 1 : 0;
    }
  }
  (void)hits;
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace vr
