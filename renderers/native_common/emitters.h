// Emitters of one frame: the records of docs/interchange.md, the alias table that picks one in
// proportion to power, the point-on-emitter sampling, and the unshadowed contribution f_q(y).
#pragma once
#include <cmath>
#include <cstdint>
#include <vector>

#include "scene_io.h"
#include "surface.h"
#include "vecmath.h"

namespace vr {

enum class EmitterType : int { Rect = 0, Disk = 1, Sphere = 2, Distant = 3, Point = 4, Triangle = 5, Vpl = 6, Dome = 7 };

struct Emitter {
  EmitterType type;
  Vec3 p, a, b, n, radiance;
  float param = 0, measure = 0, power = 0;
  float source = 0;
  // UsdLux.ShapingAPI (core/emitter_shaping.py): primary axis, cone cutoff and smooth start
  // (radians), focus exponent and tint; shaped == false leaves the emission as it is.
  Vec3 axis, focusTint;
  float coneCutoff = 0, coneSmoothStart = 0, focus = 0;
  bool shaped = false;
  // A textured emitter triangle (docs/interchange.md slots 20-25, 30, 31): corner uvs and texture.
  float uv[6] = {0, 0, 0, 0, 0, 0};
  int texture = -1;
  bool textured = false;
  // UsdLux light linking (slot 30 of a light's record, core/light_links.py): 0 lights every
  // surface, g >= 1 only surfaces whose mesh has bit g - 1.
  int linkGroup = 0;
  bool lights(uint32_t surfaceLinks) const { return linkGroup == 0 || ((surfaceLinks >> (linkGroup - 1)) & 1u); }
  static Emitter fromRecord(const float* r);
  void toRecord(float* r) const;
};

// A light sample y: which emitter and where on it. Enough to re-evaluate f at another pixel or
// frame (the identity shift of docs/spec.md).
struct LightSample {
  int emitter = -1;
  float u = 0, v = 0;
  bool empty() const { return emitter < 0; }
};

// The unshadowed contribution of y at a surface, and the shadow ray that tests V.
struct LightContribution {
  Vec3 f;              // rho/pi * Le * G, RGB
  float pHat = 0;      // luminance(f): the target function
  Vec3 toLight;        // unit direction from the surface
  float distance = 0;  // to the light point; infinity for distant lights and domes
};

// The ShapingAPI factor (RGB) of emitter e for a unit emission direction (light -> receiver).
Vec3 shapingFactor(const Emitter& e, Vec3 emitDir);

// A direction of a dome (core/environment.py): from (u, v) through the texel alias table,
// with the texel's radiance (times the record's) and the solid-angle pdf of the direction.
struct DomeDirection {
  Vec3 dir, radiance;
  float pdf = 0;
};
DomeDirection domeDirection(const Emitter& e, const float* texels, float u, float v);
// Radiance of a dome seen along world direction d (nearest texel).
Vec3 domeRadiance(const Emitter& e, const float* texels, Vec3 d);

// The cone sphere light e subtends at x (core/sphere_light.py sphere_cone): the unit axis from
// the centre towards x, sin^2 and 1 - cos of its half-angle. false where x is inside or on the
// sphere or the radius is 0: the whole area is sampled there.
struct SphereCone {
  Vec3 axis;
  float sin2Max = 0, oneMinusCosMax = 0;
};
bool sphereCone(const Emitter& e, Vec3 x, SphereCone& cone);
// atan2(y, x) by Cephes' atanf polynomial (a few float ulps) on |y| / |x| reduced to [0, 1], with
// no libm call and no branch: the initial pass's lanes compute the same bits as this scalar form
// (libm's atan2f has no vector form, and called a candidate at a time it was most of the cost).
inline float atan2Poly(float y, float x) {
  const float ax = std::fabs(x), ay = std::fabs(y);
  const float mx = ax < ay ? ay : ax, mn = ax < ay ? ax : ay;
  const float t = mx > 0 ? mn / mx : 0.0f;
  const bool big = t > 0.414213562f;   // tan(pi / 8): atan(t) = pi / 4 + atan((t - 1) / (t + 1))
  const float s = big ? (t - 1) / (t + 1) : t, z = s * s;
  float r = (((8.05374449538e-2f * z - 1.38776856032e-1f) * z + 1.99777106478e-1f) * z - 3.33329491539e-1f) * z * s + s;
  r = big ? r + 0.785398163f : r;
  r = ay > ax ? 1.57079633f - r : r;
  r = x < 0 ? 3.14159265f - r : r;
  return y < 0 ? -r : r;
}

// The sphere coordinates (u, v) of the point (u1, u2) draw uniformly in the cone's solid angle.
void sampleVisibleSphere(const SphereCone& cone, float u1, float u2, float& u, float& v);
// The pdf of point q on sphere light e as drawn from x, in the area measure, the pick not
// included (core/sphere_light.py sphere_area_pdf): cos(theta_y) / (d^2 Omega) outside (0 on the
// far side), 1 / area inside or on the sphere, 0 for a radius of 0.
float spherePointPdf(const Emitter& e, Vec3 x, Vec3 q);

class EmitterSet {
 public:
  EmitterSet() = default;
  // environment: the interchange's dome texels (kept alive by the scene), or empty; textures:
  // the scene's, which textured emitter triangles look their radiance up in.
  EmitterSet(std::vector<Emitter> emitters, float vplClamp, const std::vector<float>* environment = nullptr,
             const std::vector<TextureData>* textures = nullptr);
  int size() const { return int(emitters_.size()); }
  const Emitter& operator[](int i) const { return emitters_[i]; }
  float totalPower() const { return totalPower_; }

  // Emitter by the alias table from u0, point from (u1, u2) over the emitter's whole area (a
  // light's emission: VPLs; a shading point's candidates take sampleAt).
  LightSample sample(float u0, float u1, float u2) const;
  // The source pdf of docs/spec.md at shading point x: sample's emitter, then a sphere light's
  // point uniformly in the cone it subtends at x (core/sphere_light.py; its sphere coordinates
  // stored as (u, v)), any other emitter's as sample draws it.
  LightSample sampleAt(Vec3 x, float u0, float u1, float u2) const;
  // sampleAt's pdf of y at x in the emitter's measure (area, solid angle, or 1 for delta
  // emitters) times the pick probability; sourcePdf is the pdf of sample (no shading point).
  float sourcePdfAt(Vec3 x, const LightSample& y) const;
  float sourcePdf(const LightSample& y) const;
  LightContribution evaluate(const Surface& s, const LightSample& y) const;
  Vec3 pointOn(const LightSample& y) const;   // world position (direction for distant and dome)
  // The emitted radiance at y's point (a textured triangle's texture lookup; else `radiance`).
  Vec3 radianceAt(const LightSample& y) const;
  // What a camera ray that leaves the scene along d sees: the sum of the domes' radiance.
  Vec3 background(Vec3 d) const;
  // The alias table itself, for backends that sample on another device (Vulkan uploads it).
  const std::vector<float>& aliasProbabilities() const { return aliasProb_; }
  const std::vector<int>& aliasIndices() const { return alias_; }

 private:
  std::vector<Emitter> emitters_;
  std::vector<float> aliasProb_;
  std::vector<int> alias_;
  float totalPower_ = 0;
  float vplClamp_ = 10.0f;
  const float* texels_ = nullptr;
  const std::vector<TextureData>* textures_ = nullptr;
  std::vector<int> domes_;
};

}  // namespace vr
