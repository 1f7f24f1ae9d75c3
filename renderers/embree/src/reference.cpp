#include "reference.h"

#include "rng.h"

namespace vr {

void renderReference(const GBuffer& g, const EmitterSet& emitters, const Tracer& tracer, uint32_t seed,
                     int frame, int spp, FrameImage& img, uint64_t& rays) {
  const int W = g.width, H = g.height;
  img.variance.assign(size_t(3) * W * H, 0.0f);
  uint64_t traced = 0;
#pragma omp parallel for schedule(dynamic, 2) reduction(+ : traced)
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      size_t i = size_t(y) * W + x;
      const Surface& s = g.surfaces[i];
      double sum[3] = {0, 0, 0}, sumSq[3] = {0, 0, 0};
      if (s.valid) {
        Rng rng(seed, uint32_t(frame), uint32_t(i), Stream::Reference);
        for (int k = 0; k < spp; ++k) {
          // Named draws: the order of a call's arguments is unspecified in C++ (GCC goes right to left).
          float u0 = rng.next(), u1 = rng.next(), u2 = rng.next();
          LightSample ySample = emitters.sampleAt(s.position, u0, u1, u2);
          if (ySample.empty()) continue;
          float pdf = emitters.sourcePdfAt(s.position, ySample);
          LightContribution c = emitters.evaluate(s, ySample);
          if (!(c.pHat > 0) || !(pdf > 0)) continue;
          ++traced;
          if (!tracer.visible(s.position, s.normal, c.toLight, c.distance)) continue;
          Vec3 v = c.f / pdf;
          for (int ch = 0; ch < 3; ++ch) { sum[ch] += v[ch]; sumSq[ch] += double(v[ch]) * v[ch]; }
        }
      }
      Vec3 e = s.emission;
      for (int ch = 0; ch < 3; ++ch) {
        double mean = sum[ch] / spp;
        double var = spp > 1 ? (sumSq[ch] / spp - mean * mean) * spp / (spp - 1) / spp : 0.0;
        img.rgb[3 * i + ch] = float(mean + e[ch]);
        img.variance[3 * i + ch] = float(std::max(0.0, var));
      }
    }
  rays += traced;
}

}  // namespace vr
