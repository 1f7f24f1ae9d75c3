#include "emitters.h"

#include <cmath>

#include "albedo.h"
#include <limits>

namespace vr {
namespace {

// Shirley-Chiu concentric map of [0,1)^2 to the unit disk: area-preserving, so uniform.
void concentricDisk(float u, float v, float& dx, float& dy) {
  float a = 2 * u - 1, b = 2 * v - 1;
  if (a == 0 && b == 0) { dx = dy = 0; return; }
  float r, phi;
  if (std::fabs(a) > std::fabs(b)) { r = a; phi = (kPi / 4) * (b / a); }
  else { r = b; phi = kPi / 2 - (kPi / 4) * (a / b); }
  dx = r * std::cos(phi);
  dy = r * std::sin(phi);
}

void orthonormalBasis(Vec3 n, Vec3& t, Vec3& b) {
  float sign = std::copysign(1.0f, n.z);
  float a = -1.0f / (sign + n.z), c = n.x * n.y * a;
  t = Vec3(1 + sign * n.x * n.x * a, sign * c, -sign * n.x);
  b = Vec3(c, sign + n.y * n.y * a, -n.y);
}

// Uniform direction in the cone of half-angle acos(cosMax) around axis.
Vec3 sampleCone(Vec3 axis, float cosMax, float u, float v) {
  float cosT = 1 - u * (1 - cosMax), sinT = std::sqrt(std::max(0.0f, 1 - cosT * cosT));
  float phi = 2 * kPi * v;
  Vec3 t, b;
  orthonormalBasis(axis, t, b);
  return normalize(t * (sinT * std::cos(phi)) + b * (sinT * std::sin(phi)) + axis * cosT);
}

}  // namespace

Vec3 shapingFactor(const Emitter& e, Vec3 emitDir) {
  if (!e.shaped) return Vec3(1, 1, 1);
  float cosT = std::min(1.0f, std::max(-1.0f, dot(e.axis, emitDir)));
  float theta = std::acos(cosT);
  if (theta > e.coneCutoff) return Vec3();
  float cone = 1;
  if (e.coneSmoothStart < e.coneCutoff) {
    float t = std::min(1.0f, std::max(0.0f, (theta - e.coneSmoothStart) / (e.coneCutoff - e.coneSmoothStart)));
    cone = 1 - t * t * (3 - 2 * t);
  }
  float falloff = e.focus > 0 ? std::pow(std::fabs(cosT), e.focus) : 1.0f;
  return (e.focusTint + (Vec3(1, 1, 1) - e.focusTint) * falloff) * cone;
}

DomeDirection domeDirection(const Emitter& e, const float* texels, float u, float v) {
  DomeDirection out;
  const int off = int(e.p.x), W = int(e.p.y), H = int(e.p.z);
  Vec3 local;
  if (W == 0 || texels == nullptr) {   // constant dome: uniform over the sphere
    float z = 1 - 2 * u, r = std::sqrt(std::max(0.0f, 1 - z * z)), phi = 2 * kPi * v;
    local = Vec3(r * std::cos(phi), r * std::sin(phi), z);
    out.pdf = 1.0f / (4 * kPi);
    out.radiance = e.radiance;
  } else {
    const int n = W * H;
    float scaled = u * float(n);
    int i = std::min(int(scaled), n - 1);
    float frac = scaled - float(i);
    const float* t = texels + size_t(off + i) * 8;
    int texel = i;
    float s;   // the pick's leftover uniform, reused across the texel's longitude
    if (frac < t[4]) s = frac / t[4];
    else { texel = int(t[5]); s = (frac - t[4]) / (1 - t[4]); }
    s = std::min(s, 0.99999994f);
    const float* tx = texels + size_t(off + texel) * 8;
    int row = texel / W, col = texel - row * W;
    float x = (float(col) + s) / float(W);
    float c0 = std::cos(kPi * float(row) / float(H)), c1 = std::cos(kPi * float(row + 1) / float(H));
    float cosT = c0 + v * (c1 - c0), sinT = std::sqrt(std::max(0.0f, 1 - cosT * cosT));
    float lon = kPi * (1 - 2 * x);
    local = Vec3(sinT * std::sin(lon), cosT, sinT * std::cos(lon));
    out.pdf = tx[3];
    out.radiance = e.radiance * Vec3(tx[0], tx[1], tx[2]);
  }
  out.dir = normalize(e.a * local.x + e.b * local.y + e.n * local.z);
  return out;
}

Vec3 domeRadiance(const Emitter& e, const float* texels, Vec3 d) {
  const int off = int(e.p.x), W = int(e.p.y), H = int(e.p.z);
  if (W == 0 || texels == nullptr) return e.radiance;
  Vec3 l(dot(d, e.a), dot(d, e.b), dot(d, e.n));
  float x = 0.5f - std::atan2(l.x, l.z) / (2 * kPi);
  int col = std::min(std::max(int(x * float(W)), 0), W - 1);
  float theta = std::acos(std::min(1.0f, std::max(-1.0f, l.y)));
  int row = std::min(std::max(int(theta / kPi * float(H)), 0), H - 1);
  const float* tx = texels + size_t(off + row * W + col) * 8;
  return e.radiance * Vec3(tx[0], tx[1], tx[2]);
}

bool sphereCone(const Emitter& e, Vec3 x, SphereCone& cone) {
  const Vec3 w = x - e.p;
  const float dc2 = dot(w, w), r2 = e.param * e.param;
  if (!(e.param > 0) || !(dc2 > r2)) return false;
  cone.sin2Max = r2 / dc2;
  cone.oneMinusCosMax = cone.sin2Max / (1 + std::sqrt(1 - cone.sin2Max));   // no cancellation in a small cone
  cone.axis = w / std::sqrt(dc2);
  return true;
}

void sampleVisibleSphere(const SphereCone& cone, float u1, float u2, float& u, float& v) {
  const float t = u1 * cone.oneMinusCosMax;   // 1 - cos(theta), theta from the cone's axis at x
  const float sin2Theta = t * (2 - t), cosTheta = 1 - t;
  // alpha: the point's angle at the centre from the axis (pbrt-v4 Sphere::Sample)
  const float cosAlpha = sin2Theta / std::sqrt(cone.sin2Max) +
                         cosTheta * std::sqrt(std::max(0.0f, 1 - sin2Theta / cone.sin2Max));
  const float sinAlpha = std::sqrt(std::max(0.0f, 1 - cosAlpha * cosAlpha));
  const float phi = 2 * kPi * u2;
  Vec3 t0, t1;
  orthonormalBasis(cone.axis, t0, t1);
  const Vec3 n = cone.axis * cosAlpha + (t0 * std::cos(phi) + t1 * std::sin(phi)) * sinAlpha;
  u = std::min(1.0f, std::max(0.0f, 0.5f * (1 - n.z)));
  v = atan2Poly(n.y, n.x) / (2 * kPi);
  if (v < 0) v += 1;
  if (v >= 1) v = 0;
}

float spherePointPdf(const Emitter& e, Vec3 x, Vec3 q) {
  if (!(e.measure > 0)) return 0;
  SphereCone cone;
  if (!sphereCone(e, x, cone)) return 1 / e.measure;
  // The cone's solid-angle pdf in the area measure: cos(theta_y) / d^2 (evaluate's expressions)
  const Vec3 w = q - x;
  const float d2 = dot(w, w);
  if (!(d2 > 0)) return 0;
  const Vec3 dir = w / std::sqrt(d2);
  const float cosY = std::max(0.0f, dot(normalize(q - e.p), -dir));
  return cosY / (d2 * (2 * kPi * cone.oneMinusCosMax));
}

Emitter Emitter::fromRecord(const float* r) {
  Emitter e;
  e.type = EmitterType(int(r[0]));
  e.p = {r[1], r[2], r[3]};
  e.a = {r[4], r[5], r[6]};
  e.b = {r[7], r[8], r[9]};
  e.n = {r[10], r[11], r[12]};
  e.radiance = {r[13], r[14], r[15]};
  e.param = r[16];
  e.measure = r[17];
  e.power = r[18];
  e.source = r[19];
  e.axis = {r[20], r[21], r[22]};
  e.coneCutoff = r[23];
  e.coneSmoothStart = r[24];
  e.focus = r[25];
  e.focusTint = {r[26], r[27], r[28]};
  e.shaped = r[29] != 0;
  if (e.type == EmitterType::Triangle && r[31] != 0) {
    for (int k = 0; k < 6; ++k) e.uv[k] = r[20 + k];
    e.texture = int(r[30]);
    e.textured = true;
  }
  if (e.type != EmitterType::Triangle && e.type != EmitterType::Vpl) e.linkGroup = int(r[30]);
  return e;
}

void Emitter::toRecord(float* r) const {
  float v[32] = {float(int(type)), p.x, p.y, p.z, a.x, a.y, a.z, b.x, b.y, b.z, n.x, n.y, n.z,
                 radiance.x, radiance.y, radiance.z, param, measure, power, source,
                 axis.x, axis.y, axis.z, coneCutoff, coneSmoothStart, focus,
                 focusTint.x, focusTint.y, focusTint.z, shaped ? 1.0f : 0.0f, 0, 0};
  for (int i = 0; i < 32; ++i) r[i] = v[i];
  if (type != EmitterType::Triangle && type != EmitterType::Vpl) r[30] = float(linkGroup);
  if (type == EmitterType::Triangle && textured) {
    for (int k = 0; k < 6; ++k) r[20 + k] = uv[k];
    r[30] = float(texture);
    r[31] = 1.0f;
  }
}

EmitterSet::EmitterSet(std::vector<Emitter> emitters, float vplClamp, const std::vector<float>* environment,
                       const std::vector<TextureData>* textures)
    : emitters_(std::move(emitters)), vplClamp_(vplClamp),
      texels_(environment && !environment->empty() ? environment->data() : nullptr), textures_(textures) {
  for (int i = 0; i < int(emitters_.size()); ++i)
    if (emitters_[i].type == EmitterType::Dome) domes_.push_back(i);
  // Vose's alias method: O(1) per pick whatever the light count.
  size_t n = emitters_.size();
  aliasProb_.assign(n, 0.0f);
  alias_.assign(n, 0);
  double total = 0;
  for (auto& e : emitters_) total += std::max(0.0f, e.power);
  totalPower_ = float(total);
  if (n == 0 || total <= 0) return;
  std::vector<double> scaled(n);
  std::vector<int> small, large;
  for (size_t i = 0; i < n; ++i) {
    scaled[i] = std::max(0.0f, emitters_[i].power) * double(n) / total;
    (scaled[i] < 1.0 ? small : large).push_back(int(i));
  }
  while (!small.empty() && !large.empty()) {
    int s = small.back(), l = large.back();
    small.pop_back();
    aliasProb_[s] = float(scaled[s]);
    alias_[s] = l;
    scaled[l] = (scaled[l] + scaled[s]) - 1.0;
    if (scaled[l] < 1.0) { large.pop_back(); small.push_back(l); }
  }
  for (int i : large) { aliasProb_[i] = 1.0f; alias_[i] = i; }
  for (int i : small) { aliasProb_[i] = 1.0f; alias_[i] = i; }   // float round-off leftovers
}

LightSample EmitterSet::sample(float u0, float u1, float u2) const {
  LightSample y;
  if (emitters_.empty() || totalPower_ <= 0) return y;
  float scaled = u0 * float(emitters_.size());
  int i = std::min(int(scaled), int(emitters_.size()) - 1);
  float frac = scaled - float(i);
  y.emitter = frac < aliasProb_[i] ? i : alias_[i];
  y.u = u1;
  y.v = u2;
  return y;
}

LightSample EmitterSet::sampleAt(Vec3 x, float u0, float u1, float u2) const {
  LightSample y = sample(u0, u1, u2);
  SphereCone cone;
  if (!y.empty() && emitters_[y.emitter].type == EmitterType::Sphere && sphereCone(emitters_[y.emitter], x, cone))
    sampleVisibleSphere(cone, u1, u2, y.u, y.v);
  return y;
}

float EmitterSet::sourcePdfAt(Vec3 x, const LightSample& y) const {
  if (y.empty() || totalPower_ <= 0) return 0;
  const Emitter& e = emitters_[y.emitter];
  if (e.type != EmitterType::Sphere) return sourcePdf(y);
  return std::max(0.0f, e.power) / totalPower_ * spherePointPdf(e, x, pointOn(y));
}

float EmitterSet::sourcePdf(const LightSample& y) const {
  if (y.empty() || totalPower_ <= 0) return 0;
  const Emitter& e = emitters_[y.emitter];
  float pick = std::max(0.0f, e.power) / totalPower_;
  switch (e.type) {
    case EmitterType::Rect: case EmitterType::Disk: case EmitterType::Sphere: case EmitterType::Triangle:
      return e.measure > 0 ? pick / e.measure : 0.0f;
    case EmitterType::Distant:
      return e.measure > 0 ? pick / e.measure : pick;
    case EmitterType::Dome:
      return pick * domeDirection(e, texels_, y.u, y.v).pdf;
    default:
      return pick;   // point, VPL: a delta position
  }
}

Vec3 EmitterSet::pointOn(const LightSample& y) const {
  const Emitter& e = emitters_[y.emitter];
  switch (e.type) {
    case EmitterType::Rect: return e.p + e.a * y.u + e.b * y.v;
    case EmitterType::Disk: { float dx, dy; concentricDisk(y.u, y.v, dx, dy); return e.p + e.a * dx + e.b * dy; }
    case EmitterType::Sphere: {
      float z = 1 - 2 * y.u, r = std::sqrt(std::max(0.0f, 1 - z * z)), phi = 2 * kPi * y.v;
      return e.p + Vec3(r * std::cos(phi), r * std::sin(phi), z) * e.param;
    }
    case EmitterType::Triangle: {
      float su = std::sqrt(y.u);
      return e.p + e.a * (su * (1 - y.v)) + e.b * (su * y.v);
    }
    case EmitterType::Distant:
      return e.measure > 0 ? sampleCone(e.p, e.param, y.u, y.v) : e.p;
    case EmitterType::Dome: return domeDirection(e, texels_, y.u, y.v).dir;
    default: return e.p;
  }
}

Vec3 EmitterSet::radianceAt(const LightSample& y) const {
  const Emitter& e = emitters_[y.emitter];
  if (!e.textured || textures_ == nullptr) return e.radiance;
  float su = std::sqrt(y.u), b1 = su * (1 - y.v), b2 = su * y.v, b0 = 1 - b1 - b2;   // pointOn's barycentrics
  float u = e.uv[0] * b0 + e.uv[2] * b1 + e.uv[4] * b2, v = e.uv[1] * b0 + e.uv[3] * b1 + e.uv[5] * b2;
  return e.radiance * textureLookup((*textures_)[size_t(e.texture)], u, v);
}

Vec3 EmitterSet::background(Vec3 d) const {
  Vec3 sum;
  for (int i : domes_) sum += domeRadiance(emitters_[i], texels_, d);
  return sum;
}

LightContribution EmitterSet::evaluate(const Surface& s, const LightSample& y) const {
  LightContribution c;
  if (y.empty() || !s.valid) return c;
  const Emitter& e = emitters_[y.emitter];
  if (!e.lights(s.lightLinks)) return c;   // light linking: not this surface's light
  Vec3 brdf = s.albedo * (1.0f / kPi);
  if (e.type == EmitterType::Dome) {   // a distant environment: unoccluded beyond the scene
    DomeDirection dd = domeDirection(e, texels_, y.u, y.v);
    float cosX = dot(s.normal, dd.dir);
    if (cosX <= 0) return c;
    c.toLight = dd.dir;
    c.distance = std::numeric_limits<float>::infinity();
    c.f = brdf * dd.radiance * cosX;
    c.pHat = luminance(c.f);
    if (!(c.pHat > 0) || !std::isfinite(c.pHat)) { c.pHat = 0; c.f = Vec3(); }
    return c;
  }
  Vec3 q = pointOn(y);
  if (e.type == EmitterType::Distant) {
    float cosX = dot(s.normal, q);
    if (cosX <= 0) return c;
    c.toLight = q;
    c.distance = std::numeric_limits<float>::infinity();
    c.f = brdf * e.radiance * cosX;   // radiance (solid-angle measure) or irradiance (delta)
  } else {
    Vec3 w = q - s.position;
    float d2 = dot(w, w);
    if (!(d2 > 0)) return c;
    float d = std::sqrt(d2);
    Vec3 dir = w / d;
    float cosX = dot(s.normal, dir);
    if (cosX <= 0) return c;
    float g;
    switch (e.type) {
      case EmitterType::Point:
        g = cosX / d2;
        break;
      case EmitterType::Vpl:
        // Keller's clamp of the geometry term keeps VPL singularities bounded (biased, documented).
        g = std::min(cosX * std::max(0.0f, dot(e.n, -dir)) / d2, vplClamp_);
        break;
      case EmitterType::Sphere: {
        Vec3 ny = normalize(q - e.p);
        g = cosX * std::max(0.0f, dot(ny, -dir)) / d2;
        break;
      }
      default:
        g = cosX * std::max(0.0f, dot(e.n, -dir)) / d2;
    }
    if (g <= 0) return c;
    c.toLight = dir;
    c.distance = d;
    c.f = brdf * (e.textured ? radianceAt(y) : e.radiance) * g;
    if (e.shaped) c.f = c.f * shapingFactor(e, -dir);
  }
  c.pHat = luminance(c.f);
  if (!(c.pHat > 0) || !std::isfinite(c.pHat)) { c.pHat = 0; c.f = Vec3(); }
  return c;
}

}  // namespace vr
