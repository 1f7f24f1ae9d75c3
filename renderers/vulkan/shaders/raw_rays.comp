#version 460
#extension GL_GOOGLE_include_directive : require
#ifdef VR_RAY_QUERY   // the ray-query build of this pass (trace.glsl)
#extension GL_EXT_ray_query : require
#endif
// --raw-ray-baseline (timeRawRays in renderers/embree/src/frame_loop.cpp): the frame's shadow-ray
// count traced bare, with no resampling around it, so a frame's time can be read against the
// cost of its rays alone. After the frame, two dispatches (push constants): mode 0 lists the
// G-buffer's valid pixels (in atomic order: only the set matters for timing); mode 1, the timed
// one, traces ray j from valid pixel rawPixels[j % count] to a light drawn with Stream::RawBench.
layout(local_size_x = 64) in;
#include "gpu_params.h"
layout(push_constant) uniform RawRaysBlock { RawRays C; };
#include "common.glsl"
layout(std430, set = 0, binding = BINDING_RAW_PIXELS) buffer RawPixels { int rawPixels[]; };
#include "restir_common.glsl"


void main() {
  // 2D dispatch: a frame's rays can pass 65535 workgroups in x.
  uint j = gl_GlobalInvocationID.y * gl_NumWorkGroups.x * 64u + gl_GlobalInvocationID.x;
  if (C.mode == 0) {
    if (j < uint(F.width * F.height) && gbuf[GBUFFER_TEXEL_VEC4S * j].w > 0.5) rawPixels[atomicAdd(counters[COUNTER_RAW_PIXELS], 1u)] = int(j);
    return;
  }
  uint count = counters[COUNTER_RAW_PIXELS];
  if (j >= uint(C.rayCount) || count == 0u) return;
  Surface s = LOAD_SURFACE(gbuf, rawPixels[j % count]);
  Rng rng = makeRng(uint(F.seed), uint(F.frame), j, STREAM_RAWBENCH);
  float u0 = rngNext(rng), u1 = rngNext(rng), u2 = rngNext(rng);
  LightSample ys = sampleEmitters(u0, u1, u2);
  vec3 dir = s.normal;
  float dist = 1.0;
  if (!sampleEmpty(ys)) {
    Emitter e = loadEmitter(ys.emitter, false);
    LightContribution c = evaluateEmitterOf(s, e, sampleAtOf(e, s.position, ys));
    if (c.pHat > 0.0) { dir = c.toLight; dist = c.distance; }
  }
  // Counted, so that no compiler drops the ray.
  if (visible(s.position, s.normal, dir, dist)) atomicAdd(counters[COUNTER_RAW_VISIBLE], 1u);
}
