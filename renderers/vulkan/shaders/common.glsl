// The resources every pass sees (one descriptor set layout for all pipelines) and the packed
// layouts of the G-buffer and the reservoirs. Binding 1 is each pass's own parameter block,
// declared by the pass shader before it includes this file.
#ifndef VR_COMMON_GLSL
#define VR_COMMON_GLSL

#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_arithmetic : require

#define PI 3.14159265358979323846
#define INF uintBitsToFloat(0x7F800000u)

#include "gpu_params.h"
layout(std140, set = 0, binding = BINDING_FRAME) uniform FrameBlock { FrameConstants F; };

layout(std430, set = 0, binding = BINDING_NODES) readonly buffer BvhNodes { vec4 nodes[]; };                   // BVH_NODE_VEC4S a node
layout(std430, set = 0, binding = BINDING_TRIANGLES) readonly buffer Triangles { vec4 tris[]; };               // TRIANGLE_VEC4S a triangle
layout(std430, set = 0, binding = BINDING_MESHES) readonly buffer Meshes { vec4 meshData[]; };                 // MESH_VEC4S a mesh
layout(std430, set = 0, binding = BINDING_EMITTERS) readonly buffer Emitters { vec4 emitterData[]; };          // EMITTER_VEC4S an emitter
layout(std430, set = 0, binding = BINDING_ALIAS) readonly buffer Alias { vec2 aliasTable[]; };                 // (prob, index bits)
layout(std430, set = 0, binding = BINDING_PREV_EMITTERS) readonly buffer PrevEmitters { vec4 prevEmitterData[]; };
layout(std430, set = 0, binding = BINDING_GBUFFER) buffer GBufferCur { vec4 gbuf[]; };                         // GBUFFER_TEXEL_VEC4S a pixel
layout(std430, set = 0, binding = BINDING_GBUFFER_PREV) readonly buffer GBufferPrev { vec4 gbufPrev[]; };
layout(std430, set = 0, binding = BINDING_RES_CANONICAL) buffer ResCanonical { vec4 resCanonical[]; };         // RESERVOIR_VEC4S a pixel
layout(std430, set = 0, binding = BINDING_RES_TEMPORAL) buffer ResTemporal { vec4 resTemporal[]; };
layout(std430, set = 0, binding = BINDING_RES_SPATIAL) buffer ResSpatial { vec4 resSpatial[]; };
layout(std430, set = 0, binding = BINDING_RES_STORED) readonly buffer ResStored { vec4 resStored[]; };
layout(std430, set = 0, binding = BINDING_OUT_COLOR) buffer OutColor { vec4 outColor[]; };
layout(std430, set = 0, binding = BINDING_OUT_AUX) writeonly buffer OutAux { vec4 outAux[]; };                 // vbar, W, M
layout(std430, set = 0, binding = BINDING_OUT_VARIANCE) buffer OutVariance { vec4 outVariance[]; };
layout(std430, set = 0, binding = BINDING_COUNTERS) buffer Counters { uint counters[]; };                      // COUNTER_* (gpu_params.h)
layout(std430, set = 0, binding = ENVIRONMENT_BINDING) readonly buffer Environment { vec4 envTexels[]; };      // ENV_TEXEL_VEC4S a dome texel

// A shading point of the G-buffer (renderers/native_common/surface.h).
struct Surface {
  bool valid;
  vec3 position;
  vec3 normal;        // geometric, facing the camera
  vec3 albedo;
  vec3 emission;
  float viewDepth;
  int mesh;
  vec3 localPosition;
};

Surface unpackSurface(vec4 g0, vec4 g1, vec4 g2, vec4 g3, vec4 g4) {
  Surface s;
  s.valid = g0.w > 0.5;
  s.position = g0.xyz;
  s.normal = g1.xyz;
  s.viewDepth = g1.w;
  s.albedo = g2.xyz;
  s.mesh = floatBitsToInt(g2.w);
  s.emission = g3.xyz;
  s.localPosition = g4.xyz;
  return s;
}
#define LOAD_SURFACE(buf, i) unpackSurface(buf[GBUFFER_TEXEL_VEC4S * (i)], buf[GBUFFER_TEXEL_VEC4S * (i) + 1], \
  buf[GBUFFER_TEXEL_VEC4S * (i) + 2], buf[GBUFFER_TEXEL_VEC4S * (i) + 3], buf[GBUFFER_TEXEL_VEC4S * (i) + 4])

float luminance(vec3 c) { return 0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z; }
float maxAbs(vec3 a) { return max(abs(a.x), max(abs(a.y), abs(a.z))); }
// As vecmath.h: a / l is a * (1 / l) there.
vec3 safeNormalize(vec3 a) { float l = length(a); return l > 0.0 ? a * (1.0 / l) : vec3(0.0); }

// Shadow-ray counts: a subgroup's sum, one global atomic per subgroup and pass. No shared
// memory and no barrier: on lavapipe a barrier is a suspension point of the coroutine each
// invocation vector runs in, and its live state is saved and restored around it.
void beginRayCount() {}
void endRayCount(uint rays, uint counter) {
  uint total = subgroupAdd(rays);
  if (subgroupElect() && total > 0u) atomicAdd(counters[counter], total);
}

#endif
