#version 460
#extension GL_GOOGLE_include_directive : require
#ifdef VR_RAY_QUERY   // the ray-query build of this pass (trace.glsl)
#extension GL_EXT_ray_query : require
#endif
// Initial RIS and the optional initial visibility ray (frame_loop.cpp "initial").
layout(local_size_x = 8, local_size_y = 8) in;
#include "gpu_params.h"
layout(std140, set = 0, binding = BINDING_PASS) uniform InitialSamplingParamsBlock { InitialSamplingParams P; };
// The block's switches as specialization constants (gpu_params.h SPEC_*).
layout(constant_id = SPEC_ENABLE_INITIAL_VISIBILITY) const int enableInitialVisibility = 0;
layout(constant_id = SPEC_DISCARD_INVISIBLE_INITIAL) const int discardInvisibleInitial = 0;
#include "common.glsl"
#include "restir_common.glsl"

void main() {
  beginRayCount();
  int x = int(gl_GlobalInvocationID.x), y = int(gl_GlobalInvocationID.y);
  uint rays = 0u;
  if (x < F.width && y < F.height) {
    int i = y * F.width + x;
    Surface s = LOAD_SURFACE(gbuf, i);
    Reservoir r = emptyReservoir();
    if (s.valid) {
      Rng rng = makeRng(uint(F.seed), uint(F.frame), uint(i), STREAM_INITIAL);
      LightContribution selected;
      r = sampleInitial(s, P.numInitialSamples, rng, selected);
      if (enableInitialVisibility != 0 && !reservoirEmpty(r)) {
        rays += traceVisibilityWith(r, s, selected, x, y);
        if (discardInvisibleInitial != 0 && r.vbar == 0.0) clearSample(r);
      }
    }
    STORE_RESERVOIR(resCanonical, i, r);
  }
  endRayCount(rays, COUNTER_INITIAL);
}
