#include "instant_radiosity.h"

#include <cmath>

#include "albedo.h"
#include "rng.h"

namespace vr {
namespace {

Vec3 cosineDirection(Vec3 n, float u, float v) {
  float r = std::sqrt(u), phi = 2 * kPi * v;
  float x = r * std::cos(phi), y = r * std::sin(phi), z = std::sqrt(std::max(0.0f, 1 - u));
  Vec3 t = std::fabs(n.x) > 0.5f ? normalize(cross(n, Vec3(0, 1, 0))) : normalize(cross(n, Vec3(1, 0, 0)));
  Vec3 b = cross(n, t);
  return normalize(t * x + b * y + n * z);
}

Vec3 uniformSphere(float u, float v) {
  float z = 1 - 2 * u, r = std::sqrt(std::max(0.0f, 1 - z * z)), phi = 2 * kPi * v;
  return {r * std::cos(phi), r * std::sin(phi), z};
}

}  // namespace

EmitterSet frameEmitters(const SceneData& scene, int frame, const Tracer& tracer, uint64_t& raysTraced) {
  std::vector<Emitter> emitters;
  const std::vector<float>& rec = scene.emitters[frame];
  for (int i = 0; i < scene.emitterCount; ++i) emitters.push_back(Emitter::fromRecord(&rec[size_t(i) * kEmitterFloats]));
  if (scene.vplCount == 0) return EmitterSet(std::move(emitters), scene.vplClamp, &scene.environment, &scene.textures);

  EmitterSet primary(emitters, scene.vplClamp, &scene.environment, &scene.textures);
  const int paths = scene.vplCount;
  std::vector<Emitter> vpls(paths);
  std::vector<char> made(paths, 0);
  uint64_t rays = 0;
#pragma omp parallel for reduction(+ : rays) schedule(static)
  for (int i = 0; i < paths; ++i) {
    Rng rng(kVplSeed, uint32_t(frame), uint32_t(i), Stream::Vpl);
    float u0 = rng.next(), u1 = rng.next(), u2 = rng.next(), u3 = rng.next(), u4 = rng.next();
    LightSample y = primary.sample(u0, u1, u2);
    if (y.empty()) continue;
    const Emitter& e = primary[y.emitter];
    float pick = e.power / primary.totalPower();
    Vec3 origin, normal, dir, flux;
    switch (e.type) {
      case EmitterType::Rect: case EmitterType::Disk: case EmitterType::Triangle: case EmitterType::Sphere: {
        origin = primary.pointOn(y);
        normal = e.type == EmitterType::Sphere ? normalize(origin - e.p) : e.n;
        dir = cosineDirection(normal, u3, u4);
        // Le cos / (p_pick p_area p_dir) with p_dir = cos/pi: the cosine cancels.
        flux = primary.radianceAt(y) * (kPi * e.measure / (pick * paths)) * shapingFactor(e, dir);
        break;
      }
      case EmitterType::Point:
        origin = e.p;
        normal = Vec3();
        dir = uniformSphere(u3, u4);
        flux = e.radiance * (4 * kPi / (pick * paths)) * shapingFactor(e, dir);
        break;
      default:
        continue;   // distant lights deposit no VPLs (docs/methods.md: an infinite source has no finite path density)
    }
    ++rays;
    Hit h = tracer.intersect(origin + normal * rayEpsilon(origin), dir, 0.0f, 1e30f);
    if (!h.valid) continue;
    Vec3 v0, v1, v2;
    tracer.triangle(h, v0, v1, v2);
    Vec3 n = normalize(cross(v1 - v0, v2 - v0));
    if (length(n) == 0) continue;
    if (dot(n, dir) > 0) n = -n;   // face the incoming path
    Emitter vpl;
    vpl.type = EmitterType::Vpl;
    vpl.p = origin + dir * h.t;
    vpl.n = n;
    float b1, b2;
    barycentrics(vpl.p, v0, v1, v2, b1, b2);
    vpl.radiance = flux * surfaceAlbedo(scene, h.mesh, h.prim, b1, b2) * (1.0f / kPi);   // I(w) = rho Phi / pi * cos
    vpl.param = vpl.measure = 0;
    vpl.power = luminance(vpl.radiance) * kPi;
    vpl.source = -1000000.0f - float(i);
    vpls[i] = vpl;
    made[i] = vpl.power > 0;
  }
  raysTraced += rays;
  for (int i = 0; i < paths; ++i)
    if (made[i]) emitters.push_back(vpls[i]);
  return EmitterSet(std::move(emitters), scene.vplClamp, &scene.environment, &scene.textures);
}

}  // namespace vr
