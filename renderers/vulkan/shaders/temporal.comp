#version 460
#extension GL_GOOGLE_include_directive : require
#ifdef VR_RAY_QUERY   // the ray-query build of this pass (trace.glsl)
#extension GL_EXT_ray_query : require
#endif
// Temporal reuse (frame_loop.cpp "temporal"): reprojection with object and camera motion, the
// previous reservoir capped at m_cap, combined with the canonical one.
layout(local_size_x = 8, local_size_y = 8) in;
#include "gpu_params.h"
layout(std140, set = 0, binding = BINDING_PASS) uniform TemporalParamsBlock { TemporalParams P; };
// The block's switches as specialization constants (gpu_params.h SPEC_*).
layout(constant_id = SPEC_ENABLE_TEMPORAL) const int enableTemporal = 1;
layout(constant_id = SPEC_TEMPORAL_MIS) const int temporalMis = MIS_BALANCE;
layout(constant_id = SPEC_TEMPORAL_COMBINE) const int temporalCombine = COMBINE_NONE;
#define MAX_CANDIDATES 2   // the canonical reservoir and the previous one
#include "common.glsl"
#include "restir_common.glsl"

void main() {
  int x = int(gl_GlobalInvocationID.x), y = int(gl_GlobalInvocationID.y);
  if (x >= F.width || y >= F.height) return;
  int i = y * F.width + x;
  Reservoir c = LOAD_RESERVOIR(resCanonical, i);
  Reservoir outR = c;
  Surface s = LOAD_SURFACE(gbuf, i);
  if (s.valid && F.havePrev != 0 && enableTemporal != 0) {
    int m = MESH_VEC4S * s.mesh;
    mat4 prevToWorld = mat4(meshData[m + 4], meshData[m + 5], meshData[m + 6], meshData[m + 7]);
    vec3 xPrev = (prevToWorld * vec4(s.localPosition, 1.0)).xyz;
    vec3 cc = (F.prevCameraToCamera * vec4(xPrev, 1.0)).xyz;
    if (cc.z < 0.0) {
      float depth = -cc.z;
      float divide = F.orthographic != 0 ? 1.0 : depth;   // parallel rays: no perspective divide
      float ppx = (cc.x / divide / (F.prevTanHalfFovY * F.aspect) - F.prevShiftX + 1.0) * 0.5 * float(F.width);
      float ppy = (1.0 - cc.y / divide / F.prevTanHalfFovY + F.prevShiftY) * 0.5 * float(F.height);
      if (finiteF(ppx) && finiteF(ppy)) {
        int qx = int(floor(ppx)), qy = int(floor(ppy));
        if (qx >= 0 && qy >= 0 && qx < F.width && qy < F.height) {
          int qi = qy * F.width + qx;
          Surface ps = LOAD_SURFACE(gbufPrev, qi);
          if (ps.valid && ps.mesh == s.mesh && dot(ps.normal, s.normal) >= P.normalThreshold &&
              abs(depth - ps.viewDepth) <= P.depthThreshold * ps.viewDepth) {
            Reservoir t = LOAD_RESERVOIR(resStored, qi);
            if (reservoirFinite(t)) {
              t.M = min(t.M, P.maxHistoryLength * max(c.M, 1.0));
              t.age += 1;
              t.originX += float(x - qx);
              t.originY += float(y - qy);
              Rng rng = makeRng(uint(F.seed), uint(F.frame), uint(i), STREAM_TEMPORAL);
              candCount = 0;
              addCandidate(c, s, false);
              addCandidate(t, ps, true);
              outR = combineReservoirs(temporalMis, temporalCombine, rng);
            }
          }
        }
      }
    }
  }
  STORE_RESERVOIR(resTemporal, i, outR);
}
