#include "albedo.h"

#include <cmath>

namespace vr {
namespace {

// Texel index i on an axis of n texels; -1: black (outside the image under WrapMode::Black).
int wrapIndex(int i, int n, WrapMode mode) {
  switch (mode) {
    case WrapMode::Repeat: return ((i % n) + n) % n;
    case WrapMode::Clamp: return std::min(std::max(i, 0), n - 1);
    case WrapMode::Mirror: {
      int m = ((i % (2 * n)) + 2 * n) % (2 * n);
      return m < n ? m : 2 * n - 1 - m;
    }
    case WrapMode::Black: return i >= 0 && i < n ? i : -1;
  }
  return -1;
}

// floor(x) as a texel index, and its fraction. Far outside the image (|x| > 2^20, where a float
// has no fraction left anyway) x is first brought near the image, the same texels under each
// mode, so that the int conversion stays defined for any finite uv.
int floorIndex(float x, int n, WrapMode mode, float& frac) {
  const float kFar = 1048576.0f;
  if (std::fabs(x) > kFar) {
    if (mode == WrapMode::Clamp || mode == WrapMode::Black) x = x < 0 ? -2.0f : float(n) + 2.0f;
    else x = float(std::fmod(double(x), 2.0 * n) + 2.0 * n);   // a multiple of both periods (n, 2n)
  }
  float f = std::floor(x);
  frac = x - f;
  return int(f);
}

}  // namespace

Vec3 textureLookup(const TextureData& t, float u, float v) {
  float fx, fy;
  int i0 = floorIndex(u * float(t.width) - 0.5f, t.width, t.wrapS, fx);
  int j0 = floorIndex(v * float(t.height) - 0.5f, t.height, t.wrapT, fy);   // rows counted from the bottom
  Vec3 out;
  for (int dj = 0; dj < 2; ++dj) {
    int j = wrapIndex(j0 + dj, t.height, t.wrapT);
    float wy = dj ? fy : 1 - fy;
    for (int di = 0; di < 2; ++di) {
      int i = wrapIndex(i0 + di, t.width, t.wrapS);
      if (i < 0 || j < 0) continue;
      float w = (di ? fx : 1 - fx) * wy;
      const float* p = &t.pixels[3 * (size_t(t.height - 1 - j) * t.width + i)];
      out += Vec3(p[0], p[1], p[2]) * w;
    }
  }
  return out;
}

void barycentrics(Vec3 p, Vec3 v0, Vec3 v1, Vec3 v2, float& b1, float& b2) {
  Vec3 e1 = v1 - v0, e2 = v2 - v0, d = p - v0;
  float d11 = dot(e1, e1), d12 = dot(e1, e2), d22 = dot(e2, e2), dp1 = dot(d, e1), dp2 = dot(d, e2);
  float det = d11 * d22 - d12 * d12;
  b1 = det != 0 ? (d22 * dp1 - d12 * dp2) / det : 0.0f;
  b2 = det != 0 ? (d11 * dp2 - d12 * dp1) / det : 0.0f;
  b1 = std::max(b1, 0.0f);
  b2 = std::max(b2, 0.0f);
  float s = b1 + b2;
  if (s > 1) {
    b1 /= s;
    b2 /= s;
  }
}

Vec3 surfaceAlbedo(const SceneData& scene, int mesh, unsigned prim, float b1, float b2) {
  const MeshData& m = scene.objectMesh(size_t(mesh));
  float b0 = 1 - b1 - b2;
  Vec3 base = m.albedo;
  if (!m.cornerAlbedo.empty()) {
    const float* c = &m.cornerAlbedo[9 * size_t(prim)];
    base = Vec3(c[0], c[1], c[2]) * b0 + Vec3(c[3], c[4], c[5]) * b1 + Vec3(c[6], c[7], c[8]) * b2;
  }
  if (m.albedoTexture < 0) return base;
  const float* uv = &m.uvs[6 * size_t(prim)];
  float u = uv[0] * b0 + uv[2] * b1 + uv[4] * b2, v = uv[1] * b0 + uv[3] * b1 + uv[5] * b2;
  return base * textureLookup(scene.textures[m.albedoTexture], u, v);
}

Vec3 surfaceEmission(const SceneData& scene, int mesh, unsigned prim, float b1, float b2) {
  const MeshData& m = scene.objectMesh(size_t(mesh));   // a mesh, or an instance row's prototype
  if (m.emissionTexture < 0) return m.emission;
  const float* uv = &m.uvs[6 * size_t(prim)];
  float b0 = 1 - b1 - b2;
  float u = uv[0] * b0 + uv[2] * b1 + uv[4] * b2, v = uv[1] * b0 + uv[3] * b1 + uv[5] * b2;
  return m.emission * textureLookup(scene.textures[m.emissionTexture], u, v);
}

}  // namespace vr
