// shadePass: the pixel's colour from its final reservoir (shade.comp), and the shadow-ray
// helpers the passes share: traceVisibility and the raw-ray baseline.
#include <algorithm>
#include <chrono>

#include "candidate_targets.h"
#include "passes.h"
#include "rng.h"
#include "target_batch.h"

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
  r.vbar = v ? 1.0f : 0.0f;
  r.C = v ? c.f / c.pHat : Vec3();
  r.age = 0;
  r.originX = float(px);
  r.originY = float(py);
}

namespace {

// A pixel's colour from its final reservoir and that sample's contribution c at the pixel
// (tracing the final ray where the method does).
uint64_t shadePixel(const PassContext& ctx, const LightContribution& c, int x, int y, Reservoir& r, FrameImage& img) {
  const GBuffer& G = ctx.cur.gbuffer;
  const VisibilityReuseParams& P = ctx.params.visibility;
  const size_t i = size_t(y) * G.width + x;
  const Surface& s = G.surfaces[i];
  uint64_t rays = 0;
  Vec3 color = s.emission;
  if (s.valid && !r.empty()) {
    if (P.traceFinalVisibility) {
      if (scalarPasses()) traceVisibility(r, s, ctx.cur.emitters, ctx.tracer, x, y, rays);
      else traceVisibility(r, s, c, ctx.tracer, x, y, rays);
      color += c.f * (r.W * r.vbar);
    } else if (P.carryRgb) {
      color += r.C * (c.pHat * r.W);    // p_hat(X) W_X C = sum_i w_i Vbar_i c_i
    } else {
      color += c.f * (r.W * r.vbar);    // wyman2021: selected V; tokuyoshi2024: WIS Vbar
    }
  }
  img.rgb[3 * i] = color.x;
  img.rgb[3 * i + 1] = color.y;
  img.rgb[3 * i + 2] = color.z;
  img.vbar[i] = r.vbar;
  img.weight[i] = r.W;
  img.confidence[i] = r.M;
  return rays;
}

}  // namespace

// The final samples' contributions a row chunk at a time through the target lanes (TargetBatch:
// evaluate's values bit for bit), then each pixel's colour; scalar passes call evaluate a pixel.
// Rows in order, not tiles: the pass streams the surfaces, reservoirs and image once (tiles
// made the tokuyoshi2024 pass, which traces nothing here, slower).
uint64_t shadePass(const PassContext& ctx, std::vector<Reservoir>& final, FrameImage& img) {
  const GBuffer& G = ctx.cur.gbuffer;
  const int W = G.width, H = G.height;
  const EmitterTable table(ctx.cur.emitters);
  const bool batched = !scalarPasses();
  constexpr int kChunk = 64;
  uint64_t rays = 0;
#pragma omp parallel for schedule(dynamic, 4) reduction(+ : rays)
  for (int y = 0; y < H; ++y)
    for (int x0 = 0; x0 < W; x0 += kChunk) {
      const int x1 = std::min(W, x0 + kChunk);
      LightContribution c[kChunk];
      float pHat[kChunk];
      TargetBatch batch(ctx.cur.emitters, table, true);
      for (int x = x0; x < x1; ++x) {
        const size_t i = size_t(y) * W + x;
        const Surface& s = G.surfaces[i];
        if (!s.valid || final[i].empty()) continue;
        if (batched) batch.add(&s, final[i].y, &pHat[x - x0], &c[x - x0]);
        else c[x - x0] = ctx.cur.emitters.evaluate(s, final[i].y);
      }
      batch.flush();
      for (int x = x0; x < x1; ++x) rays += shadePixel(ctx, c[x - x0], x, y, final[size_t(y) * W + x], img);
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
  long long n = (long long)count, hits = 0;
#pragma omp parallel for reduction(+ : hits) schedule(static)
  for (long long j = 0; j < n; ++j) {
    const Surface& s = g.surfaces[valid[j % valid.size()]];
    Rng rng(seed, uint32_t(frame), uint32_t(j), Stream::RawBench);
    float u0 = rng.next(), u1 = rng.next(), u2 = rng.next();   // sequenced, unlike call arguments
    LightSample y = emitters.sampleAt(s.position, u0, u1, u2);
    LightContribution c = emitters.evaluate(s, y);
    Vec3 dir = c.pHat > 0 ? c.toLight : s.normal;
    float dist = c.pHat > 0 ? c.distance : 1.0f;
    hits += tracer.visible(s.position, s.normal, dir, dist) ? 1 : 0;
  }
  (void)hits;
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace vr
