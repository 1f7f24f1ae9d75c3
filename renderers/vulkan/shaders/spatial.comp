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

// The fresh rays of a workgroup, traced densely (ray query): only ~1/3 of the pixels trace a ray
// to their neighbour's sample, and a SIMD vector of invocations (8 on lavapipe) runs the
// traversal until its slowest lane ends, so tracing each ray where its pixel is leaves 2/3 of the
// lanes idle. The pixels queue their rays here; after a barrier invocation j traces rays j,
// j + 64, ..., setting its owner's bit; after a second barrier each pixel reads its bits back and
// resamples. bvh-compute traces in place: queued, its pass was slower on lavapipe (the shader
// BVH's walk of 8 unrelated rays a vector ends later than that of the ~3 a vector had).
#ifdef VR_RAY_QUERY
const bool denseRays = true;
#else
const bool denseRays = false;
#endif
const int workgroupSize = 64;
const int rayCapacity = workgroupSize * numSpatialSamples;   // at most a ray a neighbour
shared vec4 queuedRay[rayCapacity];    // toLight, distance
shared uint queuedOwner[rayCapacity];  // local invocation index * 32 + candidate
shared uint queuedCount;
shared uint visibleBits[workgroupSize];   // of an invocation's candidates: bit c, candidate c's ray reached the light
const bool tracesRays = spatialCombine != COMBINE_NONE && numSpatialSamples > 0;
const bool queuesRays = denseRays && tracesRays;

// traceVisibilityWith's reservoir before its ray: the ray queued (when c.pHat > 0; else it is
// invisible at once) and the sample's C kept for a visible outcome.
uint queueVisibility(inout Reservoir r, LightContribution c, int px, int py, int candidate, inout uint pending) {
  r.vbar = 0.0;
  r.C = vec3(0.0);
  r.age = 0;
  r.originX = float(px);
  r.originY = float(py);
  if (!(c.pHat > 0.0)) return 0u;
  r.C = c.f * (1.0 / c.pHat);   // kept if the ray reaches the light
  uint slot = atomicAdd(queuedCount, 1u);
  queuedRay[slot] = vec4(c.toLight, c.distance);
  queuedOwner[slot] = gl_LocalInvocationIndex * 32u + uint(candidate);
  pending |= 1u << uint(candidate);
  return 1u;
}

// The workgroup's queued rays, one an invocation at a time, from the owner pixel's surface.
void traceQueued() {
  uint count = queuedCount;
  for (uint j = gl_LocalInvocationIndex; j < count; j += uint(workgroupSize)) {
    uint owner = queuedOwner[j] / 32u;
    int ox = int(gl_WorkGroupID.x) * 8 + int(owner % 8u), oy = int(gl_WorkGroupID.y) * 8 + int(owner / 8u);
    int oi = oy * F.width + ox;
    vec3 position = gbuf[GBUFFER_TEXEL_VEC4S * oi].xyz, normal = gbuf[GBUFFER_TEXEL_VEC4S * oi + 1].xyz;
    vec4 ray = queuedRay[j];
    if (visible(position, normal, ray.xyz, ray.w)) atomicOr(visibleBits[owner], 1u << (queuedOwner[j] % 32u));
  }
}

// A candidate whose ray reached the light: vbar 1, its C as queued; else V = 0 (vbar and C 0).
void applyVisibility(uint pending) {
  uint seen = visibleBits[gl_LocalInvocationIndex];
  for (int c = 1; c < candCount; ++c) {
    if ((pending & (1u << uint(c))) == 0u) continue;
    if ((seen & (1u << uint(c))) != 0u) candRes[c].vbar = 1.0;
    else candRes[c].C = vec3(0.0);
  }
}

void main() {
  beginRayCount();
  int x = int(gl_GlobalInvocationID.x), y = int(gl_GlobalInvocationID.y);
  if (queuesRays) {
    if (gl_LocalInvocationIndex == 0u) queuedCount = 0u;
    visibleBits[gl_LocalInvocationIndex] = 0u;
    memoryBarrierShared();
    barrier();
  }
  uint rays = 0u, pending = 0u;
  bool inside = x < F.width && y < F.height, resample = false;
  int i = y * F.width + x;
  Reservoir outR;
  Rng rng;
  if (inside) {
    Reservoir t = LOAD_RESERVOIR(resTemporal, i);
    outR = t;
    Surface s = LOAD_SURFACE(gbuf, i);
    if (s.valid && numSpatialSamples > 0) {
      rng = makeRng(uint(F.seed), uint(F.frame), uint(i), STREAM_SPATIAL);
      Rng sched = makeRng(uint(F.seed), uint(F.frame), uint(i), STREAM_SCHEDULE);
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
        if (tracesRays && !reservoirEmpty(r) &&
            spatialNeedsRay(schedule, P.spatialFraction, P.maxAge, P.maxDistance, r, x, y, uSchedule)) {
          LightContribution c = evaluateEmitter(s, r.y, false);
          if (queuesRays) rays += queueVisibility(r, c, x, y, candCount, pending);
          else rays += traceVisibilityWith(r, s, c, x, y);
          pHatHere = c.pHat;
        }
        addCandidateKnown(r, ns, false, pHatHere);
      }
      resample = candCount > 1;
    }
  }
  if (queuesRays) {
    memoryBarrierShared();
    barrier();
    traceQueued();
    memoryBarrierShared();
    barrier();
  }
  if (inside) {
    if (resample) {
      if (queuesRays) applyVisibility(pending);
      outR = combineReservoirs(spatialMis, spatialCombine, rng);
    }
    STORE_RESERVOIR(resSpatial, i, outR);
  }
  endRayCount(rays, COUNTER_SPATIAL);
}
