#version 460
#extension GL_GOOGLE_include_directive : require
#ifdef VR_RAY_QUERY   // the ray-query build of this pass (trace.glsl)
#extension GL_EXT_ray_query : require
#endif
// Primary hits (renderers/embree/src/gbuffer.cpp): one camera ray through each pixel centre.
layout(local_size_x = 8, local_size_y = 8) in;
#include "gpu_params.h"
layout(std140, set = 0, binding = BINDING_PASS) uniform GBufferParamsBlock { GBufferParams P; };
#include "common.glsl"
#include "restir_common.glsl"
#include "albedo.glsl"

void main() {
  int x = int(gl_GlobalInvocationID.x), y = int(gl_GlobalInvocationID.y);
  if (x >= F.width || y >= F.height) return;
  int i = y * F.width + x;
  vec4 g0 = vec4(0.0), g1 = vec4(0.0), g2 = vec4(0.0, 0.0, 0.0, intBitsToFloat(-1)), g3 = vec4(0.0), g4 = vec4(0.0);
  float px = float(x) + 0.5, py = float(y) + 0.5;
  float cx = (2.0 * px / float(F.width) - 1.0 + F.shiftX) * F.tanHalfFovY * F.aspect;
  float cy = (1.0 - 2.0 * py / float(F.height) + F.shiftY) * F.tanHalfFovY;
  vec3 dir = safeNormalize(mat3(F.cameraToWorld) * (F.orthographic != 0 ? vec3(0.0, 0.0, -1.0) : vec3(cx, cy, -1.0)));
  vec3 origin = F.orthographic != 0 ? (F.cameraToWorld * vec4(cx, cy, 0.0, 1.0)).xyz : F.cameraToWorld[3].xyz;
  Hit h = traceRay(origin, dir, F.nearClip, F.farClip, false);
  if (h.valid) {
    vec3 v0 = tris[TRIANGLE_VEC4S * h.tri].xyz, v1 = tris[TRIANGLE_VEC4S * h.tri + 1].xyz, v2 = tris[TRIANGLE_VEC4S * h.tri + 2].xyz;
    int m = MESH_VEC4S * h.mesh;
    vec3 front = safeNormalize(cross(v1 - v0, v2 - v0));
    if (meshData[m + 8].w > 0.5) front = -front;   // left-handed winding
    if (length(front) != 0.0) {
      bool facing = dot(front, dir) < 0.0;
      vec3 pos = origin + dir * h.t;
      mat4 toLocal = mat4(meshData[m], meshData[m + 1], meshData[m + 2], meshData[m + 3]);
      g0 = vec4(pos, 1.0);
      g1 = vec4(facing ? front : -front, -(F.cameraToCamera * vec4(pos, 1.0)).z);
      vec2 b = barycentricsOf(pos, v0, v1, v2);
      vec3 albedo = surfaceAlbedo(h.mesh, h.prim, b.x, b.y, meshData[m + 8].xyz, F.meshCount);
      g2 = vec4(albedo, intBitsToFloat(h.mesh));
      g3 = vec4(facing ? surfaceEmission(h.mesh, h.prim, b.x, b.y, meshData[m + 9].xyz, F.meshCount) : vec3(0.0), 0.0);
      g4 = vec4((toLocal * vec4(pos, 1.0)).xyz, 0.0);
    }
  }
  if (g0.w == 0.0) g3 = vec4(background(dir), 0.0);   // a miss sees the domes (gbuffer.cpp addBackground)
  gbuf[GBUFFER_TEXEL_VEC4S * i] = g0;
  gbuf[GBUFFER_TEXEL_VEC4S * i + 1] = g1;
  gbuf[GBUFFER_TEXEL_VEC4S * i + 2] = g2;
  gbuf[GBUFFER_TEXEL_VEC4S * i + 3] = g3;
  gbuf[GBUFFER_TEXEL_VEC4S * i + 4] = g4;
}
