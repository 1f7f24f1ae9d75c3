#include "tracer.h"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace vr {

Tracer::Tracer(const SceneData& scene) : scene_(scene) {
  device_ = rtcNewDevice(nullptr);
  if (!device_) throw std::runtime_error("Embree: rtcNewDevice failed (error " + std::to_string(rtcGetDeviceError(nullptr)) + ")");
  for (const MeshData& m : scene.meshes) animated_ = animated_ || m.animated();
  for (const InstanceTable& t : scene.instances) animated_ = animated_ || t.animated();
  world_.resize(scene.meshes.size());
}

Tracer::~Tracer() {
  if (rtc_) rtcReleaseScene(rtc_);
  for (RTCScene p : prototypes_) rtcReleaseScene(p);
  if (device_) rtcReleaseDevice(device_);
}

void Tracer::setFrame(int frame) {
  if (rtc_ && (!animated_ || builtFrame_ == frame)) return;
  const bool first = rtc_ == nullptr;
  if (first) {
    rtc_ = rtcNewScene(device_);
    // A moving mesh gets a geometry BVH of its own, rebuilt alone each frame (low quality: it
    // is small and short-lived); the static ones are built once (high quality). Without
    // motion, one high-quality build of everything.
    if (animated_) rtcSetSceneFlags(rtc_, RTC_SCENE_FLAG_DYNAMIC);
    rtcSetSceneBuildQuality(rtc_, animated_ ? RTC_BUILD_QUALITY_LOW : RTC_BUILD_QUALITY_HIGH);
  }
  for (size_t i = 0; i < scene_.meshes.size(); ++i) {
    const MeshData& m = scene_.meshes[i];
    if (!first && !m.animated()) continue;   // its geometry and world positions stand
    const Mat4& xf = m.toWorld[frame];
    const std::vector<Vec3>& local = m.framePositions(frame);   // a deforming mesh's points of the frame
    world_[i].resize(local.size());
    for (size_t v = 0; v < local.size(); ++v) world_[i][v] = xf.point(local[v]);
    RTCGeometry g;
    float* vb;
    if (first) {
      g = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
      rtcSetGeometryBuildQuality(g, m.animated() ? RTC_BUILD_QUALITY_LOW : RTC_BUILD_QUALITY_HIGH);
      vb = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                       3 * sizeof(float), m.positions.size()));
      unsigned* ib = static_cast<unsigned*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                    3 * sizeof(unsigned), m.indices.size() / 3));
      for (size_t k = 0; k < m.indices.size(); ++k) ib[k] = m.indices[k];
    } else {
      g = rtcGetGeometry(rtc_, unsigned(i));
      vb = static_cast<float*>(rtcGetGeometryBufferData(g, RTC_BUFFER_TYPE_VERTEX, 0));
    }
    for (size_t v = 0; v < m.positions.size(); ++v) {
      vb[3 * v] = world_[i][v].x; vb[3 * v + 1] = world_[i][v].y; vb[3 * v + 2] = world_[i][v].z;
    }
    if (!first) rtcUpdateGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0);
    rtcCommitGeometry(g);
    if (first) {
      rtcAttachGeometryByID(rtc_, g, unsigned(i));   // geomID == mesh index
      rtcReleaseGeometry(g);
    }
  }
  attachInstances(first, frame);
  rtcCommitScene(rtc_);
  builtFrame_ = frame;
}

namespace {

// A prototype's triangles in its own (local) space, as a scene of its own (high quality: built once).
RTCScene prototypeScene(RTCDevice device, const MeshData& m) {
  RTCScene scene = rtcNewScene(device);
  rtcSetSceneBuildQuality(scene, RTC_BUILD_QUALITY_HIGH);
  RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
  float* vb = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                          3 * sizeof(float), m.positions.size()));
  unsigned* ib = static_cast<unsigned*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                3 * sizeof(unsigned), m.indices.size() / 3));
  for (size_t v = 0; v < m.positions.size(); ++v) {
    vb[3 * v] = m.positions[v].x; vb[3 * v + 1] = m.positions[v].y; vb[3 * v + 2] = m.positions[v].z;
  }
  for (size_t k = 0; k < m.indices.size(); ++k) ib[k] = m.indices[k];
  rtcCommitGeometry(g);
  rtcAttachGeometry(scene, g);
  rtcReleaseGeometry(g);
  rtcCommitScene(scene);
  return scene;
}

void setTransform(RTCGeometry g, const Mat4& xf) {
  float columns[12];   // RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR: the 3x4 affine part, column by column
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 3; ++r) columns[3 * c + r] = float(xf.m[r][c]);
  rtcSetGeometryTransform(g, 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, columns);
}

}  // namespace

void Tracer::attachInstances(bool first, int frame) {
  if (first)
    for (const MeshData& p : scene_.prototypes) prototypes_.push_back(prototypeScene(device_, p));
  const size_t meshes = scene_.meshes.size();
  for (size_t k = 0; k < scene_.instanceRows.size(); ++k) {
    const auto& [table, row] = scene_.instanceRows[k];
    const InstanceTable& t = scene_.instances[table];
    if (!first && !t.animated()) continue;
    const unsigned id = unsigned(meshes + k);   // geomID == object id
    RTCGeometry g = first ? rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_INSTANCE) : rtcGetGeometry(rtc_, id);
    if (first) rtcSetGeometryInstancedScene(g, prototypes_[t.prototype[row]]);
    setTransform(g, t.at(row, frame));
    rtcCommitGeometry(g);
    if (first) {
      rtcAttachGeometryByID(rtc_, g, id);
      rtcReleaseGeometry(g);
    }
  }
}

void Tracer::triangle(const Hit& h, Vec3& v0, Vec3& v1, Vec3& v2) const {
  const MeshData& m = scene_.objectMesh(size_t(h.mesh));
  const uint32_t* idx = &m.indices[3 * size_t(h.prim)];
  if (size_t(h.mesh) < scene_.meshes.size()) {
    const auto& w = world_[h.mesh];
    v0 = w[idx[0]], v1 = w[idx[1]], v2 = w[idx[2]];
    return;
  }
  const Mat4& xf = scene_.objectToWorld(size_t(h.mesh), builtFrame_);
  v0 = xf.point(m.positions[idx[0]]), v1 = xf.point(m.positions[idx[1]]), v2 = xf.point(m.positions[idx[2]]);
}

Hit Tracer::intersect(Vec3 o, Vec3 d, float tnear, float tfar) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh{};
  rh.ray.org_x = o.x; rh.ray.org_y = o.y; rh.ray.org_z = o.z;
  rh.ray.dir_x = d.x; rh.ray.dir_y = d.y; rh.ray.dir_z = d.z;
  rh.ray.tnear = tnear; rh.ray.tfar = tfar;
  rh.ray.mask = 0xFFFFFFFF;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(rtc_, &ctx, &rh);
  Hit h;
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return h;
  h.valid = true;
  h.t = rh.ray.tfar;
  h.mesh = int(rh.hit.instID[0] != RTC_INVALID_GEOMETRY_ID ? rh.hit.instID[0] : rh.hit.geomID);   // the object
  h.prim = rh.hit.primID;
  h.geometricNormal = Vec3(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
  return h;
}

void Tracer::intersectPacket(Vec3 o, const Vec3* dirs, int n, float tnear, float tfar, Hit* hits) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  alignas(32) RTCRayHit8 rh;
  alignas(32) int valid[kPacket];
  for (int k = 0; k < kPacket; ++k) {
    valid[k] = k < n ? -1 : 0;
    Vec3 d = dirs[k < n ? k : 0];
    rh.ray.org_x[k] = o.x; rh.ray.org_y[k] = o.y; rh.ray.org_z[k] = o.z;
    rh.ray.dir_x[k] = d.x; rh.ray.dir_y[k] = d.y; rh.ray.dir_z[k] = d.z;
    rh.ray.tnear[k] = tnear; rh.ray.tfar[k] = tfar;
    rh.ray.time[k] = 0;
    rh.ray.mask[k] = 0xFFFFFFFF;
    rh.ray.id[k] = unsigned(k);
    rh.ray.flags[k] = 0;
    rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
  }
  rtcIntersect8(valid, rtc_, &ctx, &rh);
  for (int k = 0; k < n; ++k) {
    Hit& h = hits[k];
    h = Hit();
    if (rh.hit.geomID[k] == RTC_INVALID_GEOMETRY_ID) continue;
    h.valid = true;
    h.t = rh.ray.tfar[k];
    h.mesh = int(rh.hit.instID[0][k] != RTC_INVALID_GEOMETRY_ID ? rh.hit.instID[0][k] : rh.hit.geomID[k]);
    h.prim = rh.hit.primID[k];
    h.geometricNormal = Vec3(rh.hit.Ng_x[k], rh.hit.Ng_y[k], rh.hit.Ng_z[k]);
  }
}

bool Tracer::visible(Vec3 x, Vec3 n, Vec3 toLight, float distance) const {
  float eps = rayEpsilon(x);
  Vec3 o = x + n * eps;
  float tfar = std::isinf(distance) ? std::numeric_limits<float>::infinity()
                                    : distance - eps - rayEpsilon(x + toLight * distance);
  if (!(tfar > 0)) return true;
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRay r{};
  r.org_x = o.x; r.org_y = o.y; r.org_z = o.z;
  r.dir_x = toLight.x; r.dir_y = toLight.y; r.dir_z = toLight.z;
  r.tnear = 0; r.tfar = tfar;
  r.mask = 0xFFFFFFFF;
  rtcOccluded1(rtc_, &ctx, &r);
  return r.tfar >= 0;   // Embree sets tfar = -inf on a hit
}

}  // namespace vr
