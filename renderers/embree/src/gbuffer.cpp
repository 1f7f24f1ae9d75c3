#include "gbuffer.h"

#include <algorithm>
#include <cmath>

#include "albedo.h"
#include "passes.h"

namespace vr {

Vec3 Camera::direction(float px, float py) const {
  if (orthographic) return normalize(toWorld.vector(Vec3(0, 0, -1)));
  float x = (2 * px / width - 1 + shiftX) * tanHalfFovY * aspect;
  float y = (1 - 2 * py / height + shiftY) * tanHalfFovY;
  return normalize(toWorld.vector(Vec3(x, y, -1)));
}

Vec3 Camera::originAt(float px, float py) const {
  if (!orthographic) return origin();
  float x = (2 * px / width - 1 + shiftX) * tanHalfFovY * aspect;
  float y = (1 - 2 * py / height + shiftY) * tanHalfFovY;
  return toWorld.point(Vec3(x, y, 0));
}

bool Camera::project(Vec3 world, float& px, float& py, float& viewDepth) const {
  Vec3 c = toCamera.point(world);
  if (c.z >= 0) return false;
  viewDepth = -c.z;
  const float depth = orthographic ? 1.0f : viewDepth;   // parallel rays: no perspective divide
  px = (c.x / depth / (tanHalfFovY * aspect) - shiftX + 1) * 0.5f * width;
  py = (1 - c.y / depth / tanHalfFovY + shiftY) * 0.5f * height;
  return std::isfinite(px) && std::isfinite(py);
}

Camera cameraAt(const SceneData& scene, int frame) {
  Camera c;
  c.toWorld = scene.camera.toWorld[frame];
  c.toCamera = inverseAffine(c.toWorld);
  const Lens& lens = scene.camera.lens[size_t(frame)];
  c.tanHalfFovY = lens.tanHalfFovY;
  c.shiftX = lens.shiftX;
  c.shiftY = lens.shiftY;
  c.orthographic = scene.camera.orthographic;
  c.aspect = float(scene.width) / float(scene.height);
  c.nearClip = scene.camera.nearClip;
  c.farClip = scene.camera.farClip;
  c.width = scene.width;
  c.height = scene.height;
  return c;
}

namespace {

// The G-buffer sample of a camera ray's hit (invalid on a degenerate triangle).
Surface surfaceAt(const SceneData& scene, const Tracer& tracer, const Camera& camera, const std::vector<Mat4>& toLocal,
                  Vec3 origin, Vec3 dir, const Hit& h) {
  Surface s;
  const MeshData& mesh = scene.objectMesh(size_t(h.mesh));
  Vec3 v0, v1, v2;
  tracer.triangle(h, v0, v1, v2);
  Vec3 front = normalize(cross(v1 - v0, v2 - v0));
  if (mesh.leftHanded) front = -front;
  if (length(front) == 0) return s;   // degenerate triangle: no defined normal, not shaded
  bool facing = dot(front, dir) < 0;
  s.valid = true;
  s.position = origin + dir * h.t;
  s.normal = facing ? front : -front;
  float b1, b2;
  barycentrics(s.position, v0, v1, v2, b1, b2);
  s.albedo = surfaceAlbedo(scene, h.mesh, h.prim, b1, b2);
  s.emission = facing ? surfaceEmission(scene, h.mesh, h.prim, b1, b2) : Vec3();
  s.mesh = h.mesh;
  s.lightLinks = mesh.lightLinks;
  s.localPosition = toLocal[h.mesh].point(s.position);
  s.viewDepth = -camera.toCamera.point(s.position).z;
  return s;
}

}  // namespace

GBuffer renderGBuffer(const SceneData& scene, const Tracer& tracer, const Camera& camera, int frame,
                      std::vector<Surface> storage) {
  GBuffer g;
  g.surfaces = std::move(storage);
  g.width = camera.width;
  g.height = camera.height;
  g.surfaces.resize(size_t(g.width) * g.height);   // every pixel is written below, a miss as Surface()
  Vec3 origin = camera.origin();
  std::vector<Mat4> toLocal;
  for (size_t o = 0; o < scene.objectCount(); ++o) toLocal.push_back(inverseAffine(scene.objectToWorld(o, frame)));
  const bool packets = !scalarPasses();
#pragma omp parallel for schedule(dynamic, 4)
  for (int y = 0; y < g.height; ++y) {
    for (int x0 = 0; x0 < g.width; x0 += Tracer::kPacket) {
      // Camera rays of kPacket neighbouring pixels: one coherent packet.
      const int n = std::min(Tracer::kPacket, g.width - x0);
      Vec3 dirs[Tracer::kPacket], origins[Tracer::kPacket];
      Hit hits[Tracer::kPacket];
      for (int k = 0; k < n; ++k) {
        dirs[k] = camera.direction(x0 + k + 0.5f, y + 0.5f);
        origins[k] = camera.orthographic ? camera.originAt(x0 + k + 0.5f, y + 0.5f) : origin;
      }
      if (packets && !camera.orthographic) tracer.intersectPacket(origin, dirs, n, camera.nearClip, camera.farClip, hits);
      else
        for (int k = 0; k < n; ++k) hits[k] = tracer.intersect(origins[k], dirs[k], camera.nearClip, camera.farClip);
      for (int k = 0; k < n; ++k)
        g.surfaces[size_t(y) * g.width + x0 + k] =
            hits[k].valid ? surfaceAt(scene, tracer, camera, toLocal, origins[k], dirs[k], hits[k]) : Surface();
    }
  }
  return g;
}

void addBackground(GBuffer& g, const Camera& camera, const EmitterSet& emitters) {
#pragma omp parallel for schedule(static)
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) {
      Surface& s = g.surfaces[size_t(y) * g.width + x];
      if (!s.valid) s.emission = emitters.background(camera.direction(x + 0.5f, y + 0.5f));
    }
}

void writeAuxImages(const GBuffer& g, FrameImage& img) {
  const size_t N = size_t(g.width) * g.height;
  img.albedo.assign(3 * N, 0.0f);
  img.normal.assign(3 * N, 0.0f);
  for (size_t i = 0; i < N; ++i) {
    const Surface& s = g.surfaces[i];
    if (!s.valid) continue;
    const float a[3] = {s.albedo.x, s.albedo.y, s.albedo.z}, n[3] = {s.normal.x, s.normal.y, s.normal.z};
    for (int c = 0; c < 3; ++c) {
      img.albedo[3 * i + c] = a[c];
      img.normal[3 * i + c] = n[c];
    }
  }
}

}  // namespace vr
