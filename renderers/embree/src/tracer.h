// Embree scene of one frame: primary hits and counted shadow rays.
#pragma once
#include <embree3/rtcore.h>

#include <atomic>
#include <cstdint>
#include <vector>

#include "scene_io.h"
#include "vecmath.h"

namespace vr {

struct Hit {
  bool valid = false;
  float t = 0;
  int mesh = -1;           // the object (SceneData::objectMesh): a mesh, or an instance row after them
  unsigned prim = 0;
  Vec3 geometricNormal;   // unnormalized, winding order; world space (an instance's object space on its hits)
};

class Tracer {
 public:
  explicit Tracer(const SceneData& scene);
  ~Tracer();
  Tracer(const Tracer&) = delete;
  Tracer& operator=(const Tracer&) = delete;

  // The scene at `frame`: built once; after that only the meshes that move are updated (their
  // own BVHs rebuilt, the static meshes' kept), so a small mover beside a large static mesh
  // costs its own size a frame. Instances: one RTCScene per prototype, built once, and one
  // instance geometry per instance row (geomID = its object id), whose transform a moving
  // table updates each frame.
  void setFrame(int frame);
  Hit intersect(Vec3 origin, Vec3 dir, float tnear, float tfar) const;
  // Up to kPacket rays from one origin (camera rays of neighbouring pixels) as one coherent
  // Embree packet; hits[k] as intersect(origin, dirs[k], tnear, tfar) would return.
  static constexpr int kPacket = 8;
  void intersectPacket(Vec3 origin, const Vec3* dirs, int n, float tnear, float tfar, Hit* hits) const;
  // V(x, y): true when nothing blocks the segment from x (offset along n) towards the light.
  bool visible(Vec3 x, Vec3 n, Vec3 toLight, float distance) const;
  // The world-space corners of the hit's triangle at the built frame (a mesh's or an instance's).
  void triangle(const Hit& h, Vec3& v0, Vec3& v1, Vec3& v2) const;

 private:
  const SceneData& scene_;
  RTCDevice device_ = nullptr;
  RTCScene rtc_ = nullptr;
  int builtFrame_ = -1;
  bool animated_ = false;
  std::vector<std::vector<Vec3>> world_;   // per mesh (instances: their prototype's positions, moved)
  std::vector<RTCScene> prototypes_;
  void attachInstances(bool first, int frame);
};

// Offset of shadow-ray end points: proportional to the coordinates' magnitude (float spacing),
// not to the scene's size, which would bias penumbrae (docs/spec.md gotcha).
inline float rayEpsilon(Vec3 p) { return 1e-5f * (1.0f + maxAbs(p)); }

}  // namespace vr
