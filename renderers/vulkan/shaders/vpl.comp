#version 460
#extension GL_GOOGLE_include_directive : require
#ifdef VR_RAY_QUERY   // the ray-query build of this pass (trace.glsl)
#extension GL_EXT_ray_query : require
#endif
// Instant radiosity (renderers/embree/src/instant_radiosity.cpp, statement for statement): one
// invocation per light path. Path i draws u0..u4 from Stream::Vpl with the fixed seed kVplSeed,
// picks a primary emitter by the alias table (F.emitterCount / F.totalPower are the scene's own
// emitters during this pass), a point on it and a cosine direction (uniform sphere for points),
// traces one closest-hit bounce and writes the VPL record (EMITTER_VEC4S vec4, the interchange
// layout) and a valid flag (its last vec4's x, gpu_params.h VPL_OUT_VEC4S) for the host, which
// appends the valid ones in path order.
layout(local_size_x = 64) in;
#include "gpu_params.h"
layout(std140, set = 0, binding = BINDING_PASS) uniform VplParamsBlock { VplParams P; };
#include "common.glsl"
#include "restir_common.glsl"
#include "albedo.glsl"

layout(std430, set = 0, binding = BINDING_VPL_OUT) writeonly buffer VplOut { vec4 vplOut[]; };   // VPL_OUT_VEC4S a path

vec3 cosineDirection(vec3 n, float u, float v) {
  float r = sqrt(u), phi = 2.0 * float(PI) * v;
  float x = r * cos(phi), y = r * sin(phi), z = sqrt(max(0.0, 1.0 - u));
  vec3 t = abs(n.x) > 0.5 ? safeNormalize(cross(n, vec3(0.0, 1.0, 0.0))) : safeNormalize(cross(n, vec3(1.0, 0.0, 0.0)));
  vec3 b = cross(n, t);
  return safeNormalize(t * x + b * y + n * z);
}

vec3 uniformSphere(float u, float v) {
  float z = 1.0 - 2.0 * u, r = sqrt(max(0.0, 1.0 - z * z)), phi = 2.0 * float(PI) * v;
  return vec3(r * cos(phi), r * sin(phi), z);
}

void main() {
  beginRayCount();
  int i = int(gl_GlobalInvocationID.x);
  uint rays = 0u;
  if (i < P.paths) {
    bool made = false;
    vec3 vp = vec3(0.0), vn = vec3(0.0), vr = vec3(0.0);
    float power = 0.0;
    Rng rng = makeRng(P.vplSeed, uint(P.sceneFrame), uint(i), STREAM_VPL);
    float u0 = rngNext(rng), u1 = rngNext(rng), u2 = rngNext(rng), u3 = rngNext(rng), u4 = rngNext(rng);
    LightSample y = sampleEmitters(u0, u1, u2);
    if (!sampleEmpty(y)) {
      Emitter e = loadEmitter(y.emitter, false);
      float pick = e.power / F.totalPower;
      vec3 origin, normal, dir, flux;
      bool ok = true;
      if (e.type == EMITTER_RECT || e.type == EMITTER_DISK || e.type == EMITTER_TRIANGLE || e.type == EMITTER_SPHERE) {
        origin = pointOnEmitter(e, y);
        normal = e.type == EMITTER_SPHERE ? safeNormalize(origin - e.p) : e.n;
        dir = cosineDirection(normal, u3, u4);
        flux = emitterRadianceAt(e, y) * (float(PI) * e.measure / (pick * float(P.paths))) * shapingFactor(e, dir);
      } else if (e.type == EMITTER_POINT) {
        origin = e.p;
        normal = vec3(0.0);
        dir = uniformSphere(u3, u4);
        flux = e.radiance * (4.0 * float(PI) / (pick * float(P.paths))) * shapingFactor(e, dir);
      } else {
        ok = false;   // distant lights deposit no VPLs
      }
      if (ok) {
        rays = 1u;
        Hit h = traceRay(origin + normal * rayEpsilon(origin), dir, 0.0, 1e30, false);
        if (h.valid) {
          vec3 v0 = tris[TRIANGLE_VEC4S * h.tri].xyz, v1 = tris[TRIANGLE_VEC4S * h.tri + 1].xyz, v2 = tris[TRIANGLE_VEC4S * h.tri + 2].xyz;
          vec3 n = safeNormalize(cross(v1 - v0, v2 - v0));
          if (length(n) != 0.0) {
            if (dot(n, dir) > 0.0) n = -n;   // face the incoming path
            vp = origin + dir * h.t;
            vn = n;
            vec2 b = barycentricsOf(vp, v0, v1, v2);
            vec3 albedo = surfaceAlbedo(h.mesh, h.prim, b.x, b.y, meshData[MESH_VEC4S * h.mesh + 8].xyz, F.meshCount);
            vr = flux * albedo * (1.0 / float(PI));   // I(w) = rho Phi / pi * cos
            power = luminance(vr) * float(PI);
            made = power > 0.0;
          }
        }
      }
    }
    // The record of Emitter::toRecord: type, p, a, b, n, radiance, param, measure, power, source.
    vplOut[VPL_OUT_VEC4S * i] = vec4(float(EMITTER_VPL), vp);
    vplOut[VPL_OUT_VEC4S * i + 1] = vec4(0.0);
    vplOut[VPL_OUT_VEC4S * i + 2] = vec4(0.0, 0.0, vn.x, vn.y);
    vplOut[VPL_OUT_VEC4S * i + 3] = vec4(vn.z, vr);
    vplOut[VPL_OUT_VEC4S * i + 4] = vec4(0.0, 0.0, power, -1000000.0 - float(i));
    vplOut[VPL_OUT_VEC4S * i + 5] = vec4(0.0);   // not shaped
    vplOut[VPL_OUT_VEC4S * i + 6] = vec4(0.0);
    vplOut[VPL_OUT_VEC4S * i + 7] = vec4(0.0);
    vplOut[VPL_OUT_VEC4S * i + 8] = vec4(made ? 1.0 : 0.0, 0.0, 0.0, 0.0);
  }
  endRayCount(rays, COUNTER_VPL);
}
