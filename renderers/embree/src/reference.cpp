#include "reference.h"

#include <algorithm>
#include <vector>

#include "rng.h"
#include "shadow_rays.h"

namespace vr {
namespace {

// A pixel's light samples in chunks: the chunk's rays traced together (ShadowRays, one origin:
// coherent packets), then the visible ones summed in sample order, as one ray at a time would.
constexpr int kReferenceChunk = 256;

struct ReferenceChunk {
  ShadowRays rays;
  std::vector<Vec3> value;   // c.f / pdf of each queued sample
};

void referencePixel(const Surface& s, const EmitterSet& emitters, const Tracer& tracer, Rng& rng, int spp,
                    ReferenceChunk& chunk, double* sum, double* sumSq, uint64_t& traced) {
  for (int k0 = 0; k0 < spp; k0 += kReferenceChunk) {
    chunk.rays.clear();
    chunk.value.clear();
    for (int k = k0; k < std::min(spp, k0 + kReferenceChunk); ++k) {
      // Named draws: the order of a call's arguments is unspecified in C++ (GCC goes right to left).
      float u0 = rng.next(), u1 = rng.next(), u2 = rng.next();
      LightSample ySample = emitters.sample(u0, u1, u2);
      if (ySample.empty()) continue;
      float pdf = emitters.sourcePdf(ySample);
      LightContribution c = emitters.evaluate(s, ySample);
      if (!(c.pHat > 0) || !(pdf > 0)) continue;
      chunk.rays.add(s.position, s.normal, c.toLight, c.distance);
      chunk.value.push_back(c.f / pdf);
    }
    chunk.rays.trace(tracer);
    traced += uint64_t(chunk.rays.size());
    for (int j = 0; j < chunk.rays.size(); ++j) {
      if (!chunk.rays.visible(j)) continue;
      const Vec3 v = chunk.value[size_t(j)];
      for (int ch = 0; ch < 3; ++ch) { sum[ch] += v[ch]; sumSq[ch] += double(v[ch]) * v[ch]; }
    }
  }
}

}  // namespace

void renderReference(const GBuffer& g, const EmitterSet& emitters, const Tracer& tracer, uint32_t seed,
                     int frame, int spp, FrameImage& img, uint64_t& rays) {
  const int W = g.width, H = g.height;
  img.variance.assign(size_t(3) * W * H, 0.0f);
  uint64_t traced = 0;
#pragma omp parallel reduction(+ : traced)
  {
    ReferenceChunk chunk;   // one per thread
#pragma omp for schedule(dynamic, 2)
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        size_t i = size_t(y) * W + x;
        const Surface& s = g.surfaces[i];
        double sum[3] = {0, 0, 0}, sumSq[3] = {0, 0, 0};
        if (s.valid) {
          Rng rng(seed, uint32_t(frame), uint32_t(i), Stream::Reference);
          referencePixel(s, emitters, tracer, rng, spp, chunk, sum, sumSq, traced);
        }
        Vec3 e = s.emission;
        for (int ch = 0; ch < 3; ++ch) {
          double mean = sum[ch] / spp;
          double var = spp > 1 ? (sumSq[ch] / spp - mean * mean) * spp / (spp - 1) / spp : 0.0;
          img.rgb[3 * i + ch] = float(mean + e[ch]);
          img.variance[3 * i + ch] = float(std::max(0.0, var));
        }
      }
  }
  rays += traced;
}

}  // namespace vr
