#version 450
#extension GL_GOOGLE_include_directive : require
// `reference` (renderers/embree/src/reference.cpp): spp independent source samples a pixel,
// each with its own shadow ray; the mean and the variance of the mean (Welford, in float).
layout(local_size_x = 8, local_size_y = 8) in;
layout(std140, set = 0, binding = 1) uniform ReferenceParams { int spp; } P;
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
    if (s.valid) {
      Rng rng = makeRng(uint(F.seed), uint(F.frame), uint(i), STREAM_REFERENCE);
      for (int k = 0; k < P.spp; ++k) {
        // reference.cpp passes three rng.next() as arguments; GCC evaluates them right to left,
        // so the Embree binary's u0 is the third draw. Matched here, draw for draw.
        float a = rngNext(rng), b = rngNext(rng), c3 = rngNext(rng);
        LightSample ys = sampleEmitters(c3, b, a);
        vec3 v = vec3(0.0);
        if (!sampleEmpty(ys)) {
          float pdf = sourcePdf(ys);
          LightContribution c = evaluateEmitter(s, ys, false);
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
    vec3 var = P.spp > 1 ? m2 / float(P.spp - 1) / float(P.spp) : vec3(0.0);
    outColor[i] = vec4(mean + s.emission, 1.0);
    outVariance[i] = vec4(max(var, vec3(0.0)), 0.0);
    outAux[i] = vec4(0.0);
  }
  endRayCount(rays, COUNTER_REFERENCE);
}
