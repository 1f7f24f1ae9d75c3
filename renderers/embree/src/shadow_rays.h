// Shadow rays gathered as arrays (structure of arrays in Embree's 16-wide layout) and traced
// together: a pass queues a row's rays, traces them in one go, then reads the answers. Each answer
// is the one Tracer::visible gives for the same arguments, a ray at a time (shadow_rays.cpp says
// why not as packets); tests/test_embree_fast_passes.py compares the images with the
// one-ray-at-a-time loops. Measured on this machine's AVX-512 Embree (petit_coin 1280x720, one
// thread): rtcOccluded1 a ray 92 ns, rtcOccluded16 packets 60 ns, the rtcOccluded1M stream 80 ns
// (bench/README.md), but packets give a ray an answer that depends on its neighbours.
#pragma once
#include <embree3/rtcore.h>

#include <cstdint>
#include <vector>

#include "tracer.h"
#include "vecmath.h"

namespace vr {

class ShadowRays {
 public:
  static constexpr int kWidth = 16;   // rays a storage block holds
  // Queues the ray Tracer::visible(x, n, toLight, distance) traces; returns its index, which
  // visible(index) answers after trace(). A ray with an empty interval is answered at once (visible).
  int add(Vec3 x, Vec3 n, Vec3 toLight, float distance);
  // Traces every queued ray (one rtcOccluded1 each); then visible() answers.
  void trace(const Tracer& tracer);
  bool visible(int index) const { return answer_[size_t(index)] != 0; }
  int size() const { return count_; }
  // Forgets the queued rays, keeping the storage (one batch per thread, reused row after row).
  void clear() { count_ = 0; }

 private:
  struct Packet {
    RTCRay16 ray;
    alignas(64) int valid[kWidth];   // per lane: -1 traced, 0 not (an empty interval, or past the queue)
  };
  std::vector<Packet> packets_;
  std::vector<uint8_t> answer_;   // per ray
  int count_ = 0;
};

}  // namespace vr
