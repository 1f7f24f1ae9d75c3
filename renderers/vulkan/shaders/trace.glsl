// The one ray-tracing interface every pass uses: traceRay (closest or any hit) and visible (a
// shadow ray with the offsets of tracer.cpp). Two traversals sit behind it, chosen when the
// SPIR-V is compiled: VR_RAY_QUERY selects VK_KHR_ray_query against an acceleration structure
// the driver builds (ray_query.glsl); without it, the host BVH is traversed in the shader
// (bvh.glsl). Both see the same world-space triangle array tris[] and return its index, so
// everything after the hit (mesh, primitive, shading) is shared.
// Triangle t: tris[3t] = (v0, mesh), tris[3t+1] = (v1, primitive), tris[3t+2] = (v2, -).
#ifndef VR_TRACE_GLSL
#define VR_TRACE_GLSL

struct Hit { bool valid; float t; int mesh; int prim; int tri; };

#ifdef VR_RAY_QUERY
#include "ray_query.glsl"
#define TRAVERSE traceRayQuery
#else
#include "bvh.glsl"
#define TRAVERSE traceBvh
#endif

// anyHit: stop at the first hit (shadow rays); else the closest one (primary and light paths).
// t in (tmin, tmax).
Hit traceRay(vec3 o, vec3 d, float tmin, float tmax, bool anyHit) {
  Hit h = TRAVERSE(o, d, tmin, tmax, anyHit);
  if (h.valid) {
    h.mesh = floatBitsToInt(tris[TRIANGLE_VEC4S * h.tri].w);
    h.prim = floatBitsToInt(tris[TRIANGLE_VEC4S * h.tri + 1].w);
  }
  return h;
}

// Offsets of tracer.cpp: proportional to the coordinates' magnitude (float spacing).
float rayEpsilon(vec3 p) { return 1e-5 * (1.0 + maxAbs(p)); }

// V(x, y): nothing blocks the segment from x (offset along n) towards the light (tracer.cpp).
bool visible(vec3 x, vec3 n, vec3 toLight, float dist) {
  float eps = rayEpsilon(x);
  vec3 o = x + n * eps;
  float tfar = isinf(dist) ? INF : dist - eps - rayEpsilon(x + toLight * dist);
  if (!(tfar > 0.0)) return true;
  return !traceRay(o, toLight, 0.0, tfar, true).valid;
}

#endif
