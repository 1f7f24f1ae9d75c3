// The shading albedo at a primary hit (core/albedo.py is the readable definition, and
// renderers/native_common/albedo.cpp the C++ one; tests/vectors/albedo.json checks all three):
// corner albedo interpolated with the barycentrics (or the mesh's constant albedo) times the
// bilinear texture lookup at the interpolated uv. The data: one float array at binding
// ALBEDO_BINDING, laid out as gpu_params.h says (ints stored as their bits).
#ifndef VR_ALBEDO_GLSL
#define VR_ALBEDO_GLSL

#include "gpu_params.h"
layout(std430, set = 0, binding = ALBEDO_BINDING) readonly buffer AlbedoData { float albedoData[]; };

int albedoInt(int i) { return floatBitsToInt(albedoData[i]); }

// A non-negative multiple of both wrap periods (n, 2n) added before %, whose result GLSL leaves
// undefined for negative operands; texel indices stay within +-(2^20 + 2) (albedoFloor).
int albedoWrap(int i, int n, int mode) {
  int period = 2 * n;
  int k = i + period * (2097152 / period + 1);
  if (mode == WRAP_REPEAT) return k % n;
  if (mode == WRAP_CLAMP) return clamp(i, 0, n - 1);
  if (mode == WRAP_MIRROR) { int m = k % period; return m < n ? m : period - 1 - m; }
  return (i >= 0 && i < n) ? i : -1;   // WRAP_BLACK
}

// floor(x) as a texel index and its fraction; far outside (|x| > 2^20) x is brought near the
// image first, the same texels under each mode (albedo.cpp's floorIndex).
int albedoFloor(float x, int n, int mode, out float frac) {
  if (abs(x) > 1048576.0) {
    if (mode == WRAP_CLAMP || mode == WRAP_BLACK) x = x < 0.0 ? -2.0 : float(n) + 2.0;
    else x = mod(x, float(2 * n)) + float(2 * n);
  }
  float f = floor(x);
  frac = x - f;
  return int(f);
}

vec3 albedoTexel(int texels, int width, int row, int column) {
  int o = texels + 3 * (row * width + column);
  return vec3(albedoData[o], albedoData[o + 1], albedoData[o + 2]);
}

vec3 textureLookup(int texture, int meshCount, float u, float v) {
  int h = ALBEDO_MESH_WORDS * meshCount + ALBEDO_TEXTURE_WORDS * texture;
  int texels = albedoInt(h), width = albedoInt(h + 1), height = albedoInt(h + 2), wraps = albedoInt(h + 3);
  int wrapS = wraps & 3, wrapT = wraps >> 2;
  float fx, fy;
  int i0 = albedoFloor(u * float(width) - 0.5, width, wrapS, fx);
  int j0 = albedoFloor(v * float(height) - 0.5, height, wrapT, fy);   // rows counted from the bottom
  vec3 sum = vec3(0.0);
  for (int dj = 0; dj < 2; ++dj) {
    int j = albedoWrap(j0 + dj, height, wrapT);
    float wy = dj == 1 ? fy : 1.0 - fy;
    for (int di = 0; di < 2; ++di) {
      int i = albedoWrap(i0 + di, width, wrapS);
      if (i < 0 || j < 0) continue;
      sum += albedoTexel(texels, width, height - 1 - j, i) * ((di == 1 ? fx : 1.0 - fx) * wy);
    }
  }
  return sum;
}

// Triangle `prim` of mesh `mesh` at barycentrics (1 - b1 - b2, b1, b2); `constant` is the
// mesh's albedo (used without corner colours).
vec3 surfaceAlbedo(int mesh, int prim, float b1, float b2, vec3 constant, int meshCount) {
  int m = ALBEDO_MESH_WORDS * mesh;
  int corners = albedoInt(m), uvs = albedoInt(m + 1), texture = albedoInt(m + 2);
  float b0 = 1.0 - b1 - b2;
  vec3 base = constant;
  if (corners >= 0) {
    int c = corners + 9 * prim;
    base = vec3(albedoData[c], albedoData[c + 1], albedoData[c + 2]) * b0 +
           vec3(albedoData[c + 3], albedoData[c + 4], albedoData[c + 5]) * b1 +
           vec3(albedoData[c + 6], albedoData[c + 7], albedoData[c + 8]) * b2;
  }
  if (texture < 0) return base;
  int t = uvs + 6 * prim;
  float u = albedoData[t] * b0 + albedoData[t + 2] * b1 + albedoData[t + 4] * b2;
  float v = albedoData[t + 1] * b0 + albedoData[t + 3] * b1 + albedoData[t + 5] * b2;
  return base * textureLookup(texture, meshCount, u, v);
}

// The radiance mesh `mesh` emits at barycentrics (1 - b1 - b2, b1, b2) of triangle `prim`: its
// emission `constant` times its emission texture (header word 3, -1: none) at the uv (albedo.cpp).
vec3 surfaceEmission(int mesh, int prim, float b1, float b2, vec3 constant, int meshCount) {
  int m = ALBEDO_MESH_WORDS * mesh;
  int uvs = albedoInt(m + 1), texture = albedoInt(m + 3);
  if (texture < 0) return constant;
  float b0 = 1.0 - b1 - b2;
  int t = uvs + 6 * prim;
  float u = albedoData[t] * b0 + albedoData[t + 2] * b1 + albedoData[t + 4] * b2;
  float v = albedoData[t + 1] * b0 + albedoData[t + 3] * b1 + albedoData[t + 5] * b2;
  return constant * textureLookup(texture, meshCount, u, v);
}

// Barycentrics (b1, b2) of p on (v0, v1, v2), clamped into the triangle (albedo.cpp's).
vec2 barycentricsOf(vec3 p, vec3 v0, vec3 v1, vec3 v2) {
  vec3 e1 = v1 - v0, e2 = v2 - v0, d = p - v0;
  float d11 = dot(e1, e1), d12 = dot(e1, e2), d22 = dot(e2, e2), dp1 = dot(d, e1), dp2 = dot(d, e2);
  float det = d11 * d22 - d12 * d12;
  vec2 b = det != 0.0 ? vec2(d22 * dp1 - d12 * dp2, d11 * dp2 - d12 * dp1) / det : vec2(0.0);
  b = max(b, vec2(0.0));
  float s = b.x + b.y;
  return s > 1.0 ? b / s : b;
}

#endif
