#version 460
#extension GL_GOOGLE_include_directive : require
#ifdef VR_RAY_QUERY   // the ray-query build of this pass (trace.glsl)
#extension GL_EXT_ray_query : require
#endif
// Spatial reuse (frame_loop.cpp "spatial"): k neighbours in a disk, the same-surface test, the
// schedule's fresh rays from x_q to the neighbours' samples.
layout(local_size_x = 8, local_size_y = 8) in;
#include "gpu_params.h"
layout(std140, set = 0, binding = BINDING_PASS) uniform SpatialParamsBlock { SpatialParams P; };
// The block's switches as specialization constants (gpu_params.h SPEC_*); the candidate arrays
// are sized for spatial_k.
layout(constant_id = SPEC_NUM_SPATIAL_SAMPLES) const int numSpatialSamples = 1;
layout(constant_id = SPEC_SPATIAL_MIS) const int spatialMis = MIS_BALANCE;
layout(constant_id = SPEC_SPATIAL_COMBINE) const int spatialCombine = COMBINE_NONE;
layout(constant_id = SPEC_SCHEDULE) const int schedule = SCHEDULE_SPATIAL;
// One constant for every array's size: each use of an expression of a specialization constant
// would be a type of its own in SPIR-V, and the arrays passed between functions must match.
const int spatialCandidates = 1 + numSpatialSamples;
#define MAX_CANDIDATES spatialCandidates
#include "common.glsl"
#include "restir_common.glsl"

void main() {
  beginRayCount();
  int x = int(gl_GlobalInvocationID.x), y = int(gl_GlobalInvocationID.y);
  uint rays = 0u;
  if (x < F.width && y < F.height) {
    int i = y * F.width + x;
    Reservoir t = LOAD_RESERVOIR(resTemporal, i);
    Reservoir outR = t;
    Surface s = LOAD_SURFACE(gbuf, i);
    if (s.valid && numSpatialSamples > 0) {
      Rng rng = makeRng(uint(F.seed), uint(F.frame), uint(i), STREAM_SPATIAL);
      Rng sched = makeRng(uint(F.seed), uint(F.frame), uint(i), STREAM_SCHEDULE);
      bool traceSpatial = spatialCombine != COMBINE_NONE;
      candCount = 0;
      addCandidate(t, s, false);
      for (int k = 0; k < numSpatialSamples; ++k) {
        float radius = P.samplingRadius * sqrt(rngNext(rng));
        float phi = 2.0 * float(PI) * rngNext(rng);
        float uSchedule = rngNext(sched);
        int nx = x + lroundF(radius * cos(phi)), ny = y + lroundF(radius * sin(phi));
        if ((nx == x && ny == y) || nx < 0 || ny < 0 || nx >= F.width || ny >= F.height) continue;
        int ni = ny * F.width + nx;
        Surface ns = LOAD_SURFACE(gbuf, ni);
        if (!similarSurface(s, ns, P.normalThreshold, P.depthThreshold)) continue;
        Reservoir r = LOAD_RESERVOIR(resTemporal, ni);
        float pHatHere = -1.0;   // the neighbour's sample at this pixel, once its fresh ray evaluated it
        if (traceSpatial && !reservoirEmpty(r) &&
            spatialNeedsRay(schedule, P.spatialFraction, P.maxAge, P.maxDistance, r, x, y, uSchedule)) {
          LightContribution c = evaluateEmitter(s, r.y, false);
          rays += traceVisibilityWith(r, s, c, x, y);
          pHatHere = c.pHat;
        }
        addCandidateKnown(r, ns, false, pHatHere);
      }
      if (candCount > 1) outR = combineReservoirs(spatialMis, spatialCombine, rng);
    }
    STORE_RESERVOIR(resSpatial, i, outR);
  }
  endRayCount(rays, COUNTER_SPATIAL);
}
