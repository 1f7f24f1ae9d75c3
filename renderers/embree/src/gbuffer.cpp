#include "gbuffer.h"

#include <cmath>

#include "albedo.h"

namespace vr {

Vec3 Camera::direction(float px, float py) const {
  float x = (2 * px / width - 1) * tanHalfFovY * aspect;
  float y = (1 - 2 * py / height) * tanHalfFovY;
  return normalize(toWorld.vector(Vec3(x, y, -1)));
}

bool Camera::project(Vec3 world, float& px, float& py, float& viewDepth) const {
  Vec3 c = toCamera.point(world);
  if (c.z >= 0) return false;
  viewDepth = -c.z;
  px = (c.x / viewDepth / (tanHalfFovY * aspect) + 1) * 0.5f * width;
  py = (1 - c.y / viewDepth / tanHalfFovY) * 0.5f * height;
  return std::isfinite(px) && std::isfinite(py);
}

Camera cameraAt(const SceneData& scene, int frame) {
  Camera c;
  c.toWorld = scene.camera.toWorld[frame];
  c.toCamera = inverseAffine(c.toWorld);
  c.tanHalfFovY = scene.camera.tanHalfFovY;
  c.aspect = float(scene.width) / float(scene.height);
  c.nearClip = scene.camera.nearClip;
  c.farClip = scene.camera.farClip;
  c.width = scene.width;
  c.height = scene.height;
  return c;
}

GBuffer renderGBuffer(const SceneData& scene, const Tracer& tracer, const Camera& camera, int frame) {
  GBuffer g;
  g.width = camera.width;
  g.height = camera.height;
  g.surfaces.assign(size_t(g.width) * g.height, Surface());
  Vec3 origin = camera.origin();
  std::vector<Mat4> toLocal;
  for (const MeshData& m : scene.meshes) toLocal.push_back(inverseAffine(m.toWorld[frame]));
#pragma omp parallel for schedule(dynamic, 4)
  for (int y = 0; y < g.height; ++y) {
    for (int x = 0; x < g.width; ++x) {
      Vec3 dir = camera.direction(x + 0.5f, y + 0.5f);
      Hit h = tracer.intersect(origin, dir, camera.nearClip, camera.farClip);
      if (!h.valid) continue;
      Surface& s = g.surfaces[size_t(y) * g.width + x];
      const MeshData& mesh = scene.meshes[h.mesh];
      const auto& w = tracer.worldPositions(h.mesh);
      Vec3 v0 = w[mesh.indices[3 * h.prim]], v1 = w[mesh.indices[3 * h.prim + 1]], v2 = w[mesh.indices[3 * h.prim + 2]];
      Vec3 front = normalize(cross(v1 - v0, v2 - v0));
      if (mesh.leftHanded) front = -front;
      if (length(front) == 0) continue;   // degenerate triangle: no defined normal, not shaded
      bool facing = dot(front, dir) < 0;
      s.valid = true;
      s.position = origin + dir * h.t;
      s.normal = facing ? front : -front;
      float b1, b2;
      barycentrics(s.position, v0, v1, v2, b1, b2);
      s.albedo = surfaceAlbedo(scene, h.mesh, h.prim, b1, b2);
      s.emission = facing ? mesh.emission : Vec3();
      s.mesh = h.mesh;
      s.localPosition = toLocal[h.mesh].point(s.position);
      s.viewDepth = -camera.toCamera.point(s.position).z;
    }
  }
  return g;
}

void addBackground(GBuffer& g, const Camera& camera, const EmitterSet& emitters) {
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) {
      Surface& s = g.surfaces[size_t(y) * g.width + x];
      if (!s.valid) s.emission = emitters.background(camera.direction(x + 0.5f, y + 0.5f));
    }
}

}  // namespace vr
