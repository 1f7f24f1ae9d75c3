#version 460
#extension GL_GOOGLE_include_directive : require
// The shared test vectors (tests/vectors/) through the passes' own GLSL: one invocation per
// case, run by visreuse-vulkan-vectors. Albedo cases (kind 2) call albedo.glsl's surfaceAlbedo
// on the packed albedo data of a scene with one one-triangle mesh per case. Targets and selection uniforms are given,
// so the seams of restir_common.glsl are called directly: risBegin/risCandidate/risW (initial RIS,
// as sampleInitial) and P_ + combineWithTargets (as combineReservoirs, less evaluateTargets).
layout(local_size_x = 1) in;
#include "common.glsl"
#include "restir_common.glsl"
#include "albedo.glsl"

// vin[0] = number of cases, vin[1 + c] = offset of case c: kind (0 resample, 1 initial), n, mis,
// combine, then resample: n x (sample, W, M, vbar, C.rgb), n x n targets P[i][k], n uniforms;
// initial: n p_hat, n p_src, n uniforms. albedo (kind 2): mesh, b1, b2 in place of n, mis,
// combine, then the constant albedo RGB and the mesh count.
layout(std430, set = 0, binding = 18) readonly buffer VectorsIn { float vin[]; };
// 8 per case. resample: selected, sample, W, M, vbar, C.rgb; initial: selected, weight_sum, W.
layout(std430, set = 0, binding = 19) writeonly buffer VectorsOut { float vout[]; };

void main() {
  int c = int(gl_GlobalInvocationID.x);
  if (c >= int(vin[0])) return;
  int o = int(vin[1 + c]);
  int kind = int(vin[o]), n = int(vin[o + 1]), mis = int(vin[o + 2]), combine = int(vin[o + 3]);
  o += 4;
  for (int k = 0; k < 8; ++k) vout[8 * c + k] = 0.0;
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
