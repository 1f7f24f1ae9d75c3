// visreuse-embree-lane-check: sphereSincos (sphere_sincos.h) against EmitterSet::pointOn, the
// scalar path the passes evaluate light samples with, on every angle a sphere sample can have:
// v = k / 2^24 for all k (rng.h's unitFloat), u = 1/2 on a unit sphere at the origin, where
// pointOn's point is exactly (cos phi, sin phi, 0). Prints JSON: the kernel, values, mismatches.
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <vector>

#include "emitters.h"
#include "sphere_sincos.h"

int main() {
  using namespace vr;
  Emitter sphere;
  sphere.type = EmitterType::Sphere;
  sphere.param = 1;
  sphere.power = 1;
  const EmitterSet set({sphere}, 10.0f);
  constexpr uint32_t kValues = 1u << 24, kBatch = 4096;
  std::vector<float> phi(kBatch), s(kBatch), c(kBatch);
  uint64_t differ = 0;
  for (uint32_t base = 0; base < kValues; base += kBatch) {
    for (uint32_t k = 0; k < kBatch; ++k) phi[k] = 2 * kPi * (float(base + k) * (1.0f / 16777216.0f));
    sphereSincos(phi.data(), int(kBatch), s.data(), c.data());
    for (uint32_t k = 0; k < kBatch; ++k) {
      const Vec3 q = set.pointOn(LightSample{0, 0.5f, float(base + k) * (1.0f / 16777216.0f)});
      differ += std::memcmp(&q.x, &c[k], 4) != 0 || std::memcmp(&q.y, &s[k], 4) != 0;
    }
  }
  std::printf("{\"kernel\": \"%s\", \"values\": %u, \"differ\": %llu}\n", sphereSincosKernel(), kValues,
              (unsigned long long)differ);
  return 0;
}
