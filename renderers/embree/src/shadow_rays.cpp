#include "shadow_rays.h"

#include "passes.h"

namespace vr {

int ShadowRays::add(Vec3 x, Vec3 n, Vec3 toLight, float distance) {
  const int index = count_++;
  const size_t packet = size_t(index / kWidth), lane = size_t(index % kWidth);
  if (packet >= packets_.size()) {
    packets_.resize(packet + 1);
    answer_.resize(packets_.size() * kWidth);
  }
  Vec3 o;
  float tfar;
  const bool traced = shadowRay(x, n, toLight, distance, o, tfar);
  Packet& p = packets_[packet];
  p.valid[lane] = traced ? -1 : 0;
  answer_[size_t(index)] = 1;   // an empty interval is visible; trace() answers the others
  RTCRay16& r = p.ray;
  r.org_x[lane] = o.x; r.org_y[lane] = o.y; r.org_z[lane] = o.z;
  r.dir_x[lane] = toLight.x; r.dir_y[lane] = toLight.y; r.dir_z[lane] = toLight.z;
  r.tnear[lane] = 0;
  r.tfar[lane] = traced ? tfar : 0.0f;
  r.time[lane] = 0;
  r.mask[lane] = 0xFFFFFFFF;
  r.id[lane] = unsigned(index);
  r.flags[lane] = 0;
  return index;
}

void ShadowRays::trace(const Tracer& tracer) {
  // One rtcOccluded1 a ray, never a packet query: Embree's hybrid packet traversal switches
  // between its packet and single-ray kernels by how many lanes are active, and the two round a
  // hit's distance differently, so a ray whose blocker lies within an ulp of tfar got an answer
  // that depended on the other rays of its packet. Those differ between methods (which
  // candidates a pass traces), and wyman2021 stopped equalling restir seed for seed (14 pixels of
  // vpl_room's 4 frames at 320x180, seed 0). Packets were 60 ns a ray against 92, 3% of a frame.
  for (int base = 0; base < count_; base += kWidth) {
    const Packet& p = packets_[size_t(base / kWidth)];
    const int lanes = count_ - base < kWidth ? count_ - base : kWidth;
    const RTCRay16& r = p.ray;
    for (int k = 0; k < lanes; ++k)
      if (p.valid[k])
        answer_[size_t(base + k)] = tracer.unoccluded(Vec3(r.org_x[k], r.org_y[k], r.org_z[k]),
                                                      Vec3(r.dir_x[k], r.dir_y[k], r.dir_z[k]), r.tfar[k]);
  }
}

}  // namespace vr
