#version 460
#extension GL_GOOGLE_include_directive : require
#ifdef VR_RAY_QUERY   // the ray-query build of this pass (trace.glsl)
#extension GL_EXT_ray_query : require
#endif
// Shading (frame_loop.cpp "shade"): the final ray for restir / bitterli2020, else the carried
// visibility (selected V, WIS Vbar, or the RGB estimate C); the reservoir is stored.
layout(local_size_x = 8, local_size_y = 8) in;
#include "gpu_params.h"
layout(std140, set = 0, binding = BINDING_PASS) uniform VisibilityReuseParamsBlock { VisibilityReuseParams P; };
// The block's switches as specialization constants (gpu_params.h SPEC_*).
layout(constant_id = SPEC_CARRY_RGB) const int carryRgb = 0;
layout(constant_id = SPEC_TRACE_FINAL_VISIBILITY) const int traceFinalVisibility = 0;
#include "common.glsl"
#include "restir_common.glsl"

void main() {
  beginRayCount();
  int x = int(gl_GlobalInvocationID.x), y = int(gl_GlobalInvocationID.y);
  uint rays = 0u;
  if (x < F.width && y < F.height) {
    int i = y * F.width + x;
    Surface s = LOAD_SURFACE(gbuf, i);
    Reservoir r = LOAD_RESERVOIR(resSpatial, i);
    vec3 color = s.emission;
    if (s.valid && !reservoirEmpty(r)) {
      LightContribution c = evaluateEmitter(s, r.y, false);
      if (traceFinalVisibility != 0) {
        rays += traceVisibilityWith(r, s, c, x, y);
        color += c.f * (r.W * r.vbar);
      } else if (carryRgb != 0) {
        color += r.C * (c.pHat * r.W);     // p_hat(X) W_X C = sum_i w_i Vbar_i c_i
      } else {
        color += c.f * (r.W * r.vbar);     // wyman2021: selected V; tokuyoshi2024: WIS Vbar
      }
    }
    outColor[i] = vec4(color, 1.0);
    outAux[i] = vec4(r.vbar, r.W, r.M, 0.0);
    STORE_RESERVOIR(resSpatial, i, r);
  }
  endRayCount(rays, COUNTER_FINAL);
}
