// Shadow rays gathered as arrays (Embree's 16-wide packet layout, structure of arrays) and traced
// together: a pass queues a row's rays, traces them in one go, then reads the answers. Each answer
// is the one Tracer::visible gives for the same arguments (the same origin, direction and
// interval, and Embree's packet kernels test the same triangles with the same arithmetic);
// tests/test_embree_fast_passes.py compares the images with the one-ray-at-a-time loops.
// Measured on this machine's AVX-512 Embree (petit_coin 1280x720, the frame's 1.6M shadow rays,
// one thread): rtcOccluded1 a ray 92 ns, rtcOccluded16 packets 60 ns; the coherent flag (96 ns)
// and the rtcOccluded1M stream (80 ns) are slower for these rays (bench/README.md).
#pragma once
#include <embree3/rtcore.h>

#include <cstdint>
#include <vector>

#include "tracer.h"
#include "vecmath.h"

namespace vr {

class ShadowRays {
 public:
  static constexpr int kWidth = 16;   // rtcOccluded16 (native with AVX-512; Embree splits it on narrower ISAs)
  // Queues the ray Tracer::visible(x, n, toLight, distance) traces; returns its index, which
  // visible(index) answers after trace(). A ray with an empty interval is answered at once (visible).
  int add(Vec3 x, Vec3 n, Vec3 toLight, float distance);
  // Traces every queued ray: a packet query per 16 (one rtcOccluded1 a ray under
  // VISREUSE_EMBREE_SCALAR_PASSES); then visible() answers.
  void trace(const Tracer& tracer);
  bool visible(int index) const { return answer_[size_t(index)] != 0; }
  int size() const { return count_; }
  // Forgets the queued rays, keeping the storage (one batch per thread, reused row after row).
  void clear() { count_ = 0; }

 private:
  // Embree reads a packet and its valid mask with aligned 64-byte loads.
  struct Packet {
    RTCRay16 ray;
    alignas(64) int valid[kWidth];   // per lane: -1 traced, 0 not (an empty interval, or past the queue)
  };
  std::vector<Packet> packets_;
  std::vector<uint8_t> answer_;   // per ray
  int count_ = 0;
};

}  // namespace vr
