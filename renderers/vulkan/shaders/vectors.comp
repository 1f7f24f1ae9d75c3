#version 460
#extension GL_GOOGLE_include_directive : require
// The shared test vectors (tests/vectors/) through the passes' own GLSL: one invocation per
// case, run by visreuse-vulkan-vectors. Albedo cases (kind 2) call albedo.glsl's surfaceAlbedo
// on the packed albedo data of a scene with one one-triangle mesh per case. Targets and selection uniforms are given,
// so the seams of restir_common.glsl are called directly: risBegin/risCandidate/risW (initial RIS,
// as sampleInitial) and P_ + combineWithTargets (as combineReservoirs, less evaluateTargets).
layout(local_size_x = 1) in;
layout(std430, set = 0, binding = 18) readonly buffer VectorsIn { float vin[]; };
// tests/vectors/emitters.json: the dome texel table sits in vin from envBase on (8 floats a texel).
int envBase = 0;
#define EMISSION_MESH_COUNT 0   // emitter files: the albedo data holds their textures alone
#define ENV_TEXEL(k) vec4(vin[envBase + 4 * (k)], vin[envBase + 4 * (k) + 1], vin[envBase + 4 * (k) + 2], vin[envBase + 4 * (k) + 3])
#include "common.glsl"
#include "restir_common.glsl"
#include "albedo.glsl"

// vin[0] = number of cases, vin[1 + c] = offset of case c: kind (0 resample, 1 initial), n, mis,
// combine, then resample: n x (sample, W, M, vbar, C.rgb), n x n targets P[i][k], n uniforms;
// initial: n p_hat, n p_src, n uniforms. albedo (kind 2): mesh, b1, b2 in place of n, mis,
// combine, then the constant albedo RGB and the mesh count. Emitter cases (kind 10 shaping,
// 11 dome, 12 background, 13 textured triangle, 14 sphere): kind, envBase, the 32-float record,
// then dir.xyz (10, 12) or u, v (11, 13) or x.xyz, u, v, sampled (14); a textured case's
// textures are in the albedo data (no meshes). A sphere case's output: the point, its pdf.
// 8 per case. resample: selected, sample, W, M, vbar, C.rgb; initial: selected, weight_sum, W.
layout(std430, set = 0, binding = 19) writeonly buffer VectorsOut { float vout[]; };

void main() {
  int c = int(gl_GlobalInvocationID.x);
  if (c >= int(vin[0])) return;
  int o = int(vin[1 + c]);
  int kind = int(vin[o]), n = int(vin[o + 1]), mis = int(vin[o + 2]), combine = int(vin[o + 3]);
  for (int k = 0; k < 8; ++k) vout[8 * c + k] = 0.0;
  if (kind >= 10) {   // emitters.glsl: shapingFactor, domeDirection, domeRadiance
    envBase = int(vin[o + 1]);
    int r = o + 2;
    Emitter e = unpackEmitter(vec4(vin[r], vin[r + 1], vin[r + 2], vin[r + 3]), vec4(vin[r + 4], vin[r + 5], vin[r + 6], vin[r + 7]),
                              vec4(vin[r + 8], vin[r + 9], vin[r + 10], vin[r + 11]), vec4(vin[r + 12], vin[r + 13], vin[r + 14], vin[r + 15]),
                              vec4(vin[r + 16], vin[r + 17], vin[r + 18], vin[r + 19]), vec4(vin[r + 20], vin[r + 21], vin[r + 22], vin[r + 23]),
                              vec4(vin[r + 24], vin[r + 25], vin[r + 26], vin[r + 27]), vec4(vin[r + 28], vin[r + 29], vin[r + 30], vin[r + 31]));
    int a = r + 32;
    vec3 out3 = vec3(0.0);
    if (kind == 13) {   // a textured emitter triangle's radiance at the point of (u, v)
      LightSample y;
      y.emitter = 0;
      y.u = vin[a];
      y.v = vin[a + 1];
      out3 = emitterRadianceAt(e, y);
      vout[8 * c] = out3.x; vout[8 * c + 1] = out3.y; vout[8 * c + 2] = out3.z;
      return;
    }
    if (kind == 14) {   // a point drawn in the cone from x (or given) and its area pdf there
      vec3 x = vec3(vin[a], vin[a + 1], vin[a + 2]);
      LightSample y;
      y.emitter = 0;
      y.u = vin[a + 3];
      y.v = vin[a + 4];
      if (vin[a + 5] != 0.0) y = sampleAtOf(e, x, y);
      vec3 q = pointOnEmitter(e, y);
      vout[8 * c] = q.x; vout[8 * c + 1] = q.y; vout[8 * c + 2] = q.z;
      vout[8 * c + 3] = spherePointPdf(e, x, q);
      return;
    }
    if (kind == 11) {
      vec3 dir, radiance;
      float pdf;
      domeDirection(e, vin[a], vin[a + 1], dir, radiance, pdf);
      vout[8 * c] = dir.x; vout[8 * c + 1] = dir.y; vout[8 * c + 2] = dir.z;
      vout[8 * c + 3] = radiance.x; vout[8 * c + 4] = radiance.y; vout[8 * c + 5] = radiance.z;
      vout[8 * c + 6] = pdf;
      return;
    }
    vec3 d = vec3(vin[a], vin[a + 1], vin[a + 2]);
    out3 = kind == 10 ? shapingFactor(e, d) : domeRadiance(e, d);
    vout[8 * c] = out3.x; vout[8 * c + 1] = out3.y; vout[8 * c + 2] = out3.z;
    return;
  }
  o += 4;
  if (kind == 2) {
    vec3 a = surfaceAlbedo(n, 0, vin[o - 2], vin[o - 1], vec3(vin[o], vin[o + 1], vin[o + 2]), int(vin[o + 3]));
    vout[8 * c] = a.x; vout[8 * c + 1] = a.y; vout[8 * c + 2] = a.z;
    return;
  }
  if (kind == 1) {
    RisStream ris = risBegin();
    int selected = -1;
    for (int j = 0; j < n; ++j)
      if (risCandidate(ris, vin[o + j], vin[o + n + j], n, vin[o + 2 * n + j])) selected = j;
    vout[8 * c] = float(selected);
    vout[8 * c + 1] = ris.weightSum;
    vout[8 * c + 2] = risW(ris);
    return;
  }
  Surface none;
  none.valid = false;
  candCount = 0;
  for (int i = 0; i < n; ++i) {
    int b = o + 7 * i;
    Reservoir r = emptyReservoir();
    r.y.emitter = int(vin[b]);
    r.W = vin[b + 1];
    r.M = vin[b + 2];
    r.vbar = vin[b + 3];
    r.C = vec3(vin[b + 4], vin[b + 5], vin[b + 6]);
    addCandidate(r, none, false);
  }
  o += 7 * n;
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < n; ++k) P_[i][k] = vin[o + n * i + k];
  o += n * n;
  float uSelect[MAX_CANDIDATES];
  for (int i = 0; i < n; ++i) uSelect[i] = vin[o + i];
  Reservoir outR = combineWithTargets(mis, combine, uSelect);
  int selected = -1;
  for (int i = 0; i < n; ++i)
    if (!sampleEmpty(outR.y) && candRes[i].y.emitter == outR.y.emitter) selected = i;
  vout[8 * c] = float(selected);
  vout[8 * c + 1] = float(outR.y.emitter);
  vout[8 * c + 2] = outR.W;
  vout[8 * c + 3] = outR.M;
  vout[8 * c + 4] = outR.vbar;
  vout[8 * c + 5] = outR.C.x;
  vout[8 * c + 6] = outR.C.y;
  vout[8 * c + 7] = outR.C.z;
}
