#version 460
#extension GL_GOOGLE_include_directive : require
#ifdef VR_RAY_QUERY   // the ray-query build of this pass (trace.glsl)
#extension GL_EXT_ray_query : require
#endif
// `reference` (renderers/embree/src/reference.cpp): spp independent source samples a pixel,
// each with its own shadow ray; the mean and the variance of the mean (Welford, in float).
// The host splits the samples into chunks, one dispatch each (push constants): llvmpipe ends any
// loop after 65535 iterations (gallivm's loop limiter), which a pixel's nested sample and BVH
// loops pass near 256 spp, and long dispatches trip GPU watchdogs. Between chunks the running
// mean and M2 live in outColor / outVariance and the RNG resumes at draw 3 * sampleBegin.
layout(local_size_x = 8, local_size_y = 8) in;
#include "gpu_params.h"
layout(std140, set = 0, binding = BINDING_PASS) uniform ReferenceParamsBlock { ReferenceParams P; };
layout(push_constant) uniform ReferenceChunkBlock { ReferenceChunk C; };
#include "common.glsl"
#include "restir_common.glsl"

void main() {
  beginRayCount();
  int x = int(gl_GlobalInvocationID.x), y = int(gl_GlobalInvocationID.y);
  uint rays = 0u;
  if (x < F.width && y < F.height) {
    int i = y * F.width + x;
    Surface s = LOAD_SURFACE(gbuf, i);
    vec3 mean = vec3(0.0), m2 = vec3(0.0);
    if (C.sampleBegin > 0) { mean = outColor[i].xyz; m2 = outVariance[i].xyz; }
    if (s.valid) {
      Rng rng = makeRngAt(uint(F.seed), uint(F.frame), uint(i), STREAM_REFERENCE, 3u * uint(C.sampleBegin));
      for (int k = C.sampleBegin; k < C.sampleEnd; ++k) {
        // Light pick, then the point: the draw order of reference.cpp.
        float u0 = rngNext(rng), u1 = rngNext(rng), u2 = rngNext(rng);
        LightSample ys = sampleEmitters(u0, u1, u2);
        vec3 v = vec3(0.0);
        if (!sampleEmpty(ys)) {
          Emitter e = loadEmitter(ys.emitter, false);
          ys = sampleAtOf(e, s.position, ys);
          float pdf = sourcePdfAtOf(e, s.position, ys);
          LightContribution c = evaluateEmitterOf(s, e, ys);
          if (c.pHat > 0.0 && pdf > 0.0) {
            rays += 1u;
            if (visible(s.position, s.normal, c.toLight, c.distance)) v = c.f * (1.0 / pdf);
          }
        }
        vec3 delta = v - mean;
        mean += delta / float(k + 1);
        m2 += delta * (v - mean);
      }
    }
    if (C.sampleEnd < P.spp) {
      outColor[i] = vec4(mean, 1.0);
      outVariance[i] = vec4(m2, 0.0);
    } else {
      vec3 var = P.spp > 1 ? m2 / float(P.spp - 1) / float(P.spp) : vec3(0.0);
      outColor[i] = vec4(mean + s.emission, 1.0);
      outVariance[i] = vec4(max(var, vec3(0.0)), 0.0);
      outAux[i] = vec4(0.0);
    }
  }
  endRayCount(rays, COUNTER_REFERENCE);
}
