// The Vulkan passes' parameter blocks and buffer layouts, one definition read by the C++ host
// and by every GLSL pass alike (as RTXDI's parameter header): src/gpu_resources.cpp and
// src/gpu_upload.cpp fill these structs and size the buffers by the layouts below; each pass
// declares `layout(std140, binding = BINDING_PASS) uniform <Name>Block { <Name> P; };`, so the
// two sides cannot drift apart. A struct per pass, fields named for what they switch. Scalars only
// after the matrices, so the C++ layout is std140's (the host static_asserts the sizes).
// The enum values are restir_params.h's (the host static_asserts them too).
#ifndef VR_GPU_PARAMS_H
#define VR_GPU_PARAMS_H

#ifdef __cplusplus
#include <cstdint>
namespace vr::gpu {
using uint = uint32_t;
struct mat4 { float m[16]; };   // column-major, as GLSL's
#endif

// MisMode, RaySchedule, VisibilityCombine (renderers/native_common/restir_params.h)
#define MIS_BALANCE 0
#define MIS_PAIRWISE 1
#define MIS_ONE_OVER_M 2
#define SCHEDULE_SPATIAL 0
#define SCHEDULE_FRACTION 1
#define SCHEDULE_AGE 2
#define COMBINE_NONE 0
#define COMBINE_SELECTED 1
#define COMBINE_WEIGHTED_AVERAGE 2

// Spatially varying albedo (shaders/albedo.glsl, src/albedo_upload.cpp): one float array at
// ALBEDO_BINDING, ints stored as their bits. Mesh m at ALBEDO_MESH_WORDS * m: corner-albedo
// offset, uv offset, texture index, emission texture index (each -1: none). Texture t after the meshes, at
// ALBEDO_MESH_WORDS * meshCount + ALBEDO_TEXTURE_WORDS * t: texel offset, width, height,
// wrap_s + 4 wrap_t (WRAP_*). Then the arrays the offsets point at: 9 floats a triangle (corner
// RGB), 6 a triangle (corner uv), 3 a texel (rows from the image's top).
#define ALBEDO_BINDING 20
#define ENVIRONMENT_BINDING 21   // dome texels (shaders/common.glsl), ENV_TEXEL_VEC4S a texel
#define ACCEL_BINDING 22         // the ray-query traversal's top level (shaders/ray_query.glsl)
#define ALBEDO_MESH_WORDS 4
#define ALBEDO_TEXTURE_WORDS 4
#define WRAP_REPEAT 0   // native_common/scene_io.h WrapMode, core/ir.py WRAP_MODES
#define WRAP_CLAMP 1
#define WRAP_MIRROR 2
#define WRAP_BLACK 3

// The bindings of set 0 before ALBEDO_BINDING (shaders/common.glsl declares the buffers, the
// host's enum is src/gpu_bindings.h's Binding).
#define BINDING_FRAME 0           // FrameConstants
#define BINDING_PASS 1            // each pass's own parameter block
#define BINDING_NODES 2
#define BINDING_TRIANGLES 3
#define BINDING_MESHES 4
#define BINDING_EMITTERS 5
#define BINDING_ALIAS 6
#define BINDING_PREV_EMITTERS 7
#define BINDING_GBUFFER 8
#define BINDING_GBUFFER_PREV 9
#define BINDING_RES_CANONICAL 10
#define BINDING_RES_TEMPORAL 11
#define BINDING_RES_SPATIAL 12
#define BINDING_RES_STORED 13
#define BINDING_OUT_COLOR 14
#define BINDING_OUT_AUX 15
#define BINDING_OUT_VARIANCE 16
#define BINDING_COUNTERS 17
#define BINDING_VPL_OUT 18        // vpl.comp
#define BINDING_RAW_PIXELS 19     // raw_rays.comp

// Buffer layouts: the size of one element of each storage buffer of shaders/common.glsl, in
// vec4s (the shaders index the buffers as vec4 arrays; the host sizes, packs and copies them in
// bytes = count * VEC4S * 16). One definition for both sides, so a stride cannot drift.
#define BVH_NODE_VEC4S 2        // min.xyz, first (int bits) | max.xyz, count (int bits): src/bvh.h
#define TRIANGLE_VEC4S 3        // v0.xyz, mesh (bits) | v1.xyz, prim (bits) | v2.xyz, 0
#define MESH_VEC4S 10           // world -> local (mat4), previous local -> world (mat4),
                                // (albedo, left-handed), (emission, 0): src/gpu_upload.cpp
#define EMITTER_VEC4S 8         // an emitter record: native_common/scene_io.h kEmitterFloats / 4
#define ALIAS_FLOATS 2          // an alias table entry: (probability, index as int bits)
#define ENV_TEXEL_VEC4S 2       // a dome texel
#define GBUFFER_TEXEL_VEC4S 5   // a Surface (shaders/common.glsl unpackSurface)
#define RESERVOIR_VEC4S 4       // a reservoir (shaders/reservoir.glsl)
#define OUTPUT_TEXEL_VEC4S 1    // outColor (rgb), outAux (vbar, W, M), outVariance (rgb)
#define VPL_OUT_VEC4S (EMITTER_VEC4S + 1)   // a light path's VPL record, then (made, 0, 0, 0)

// The ray counters (uint slots of the counters buffer, binding 17).
#define COUNTER_INITIAL 0u       // shadow rays of each pass
#define COUNTER_SPATIAL 1u
#define COUNTER_FINAL 2u
#define COUNTER_REFERENCE 3u
#define COUNTER_VPL 4u           // light path rays (vpl.comp)
#define COUNTER_RAW_PIXELS 5u    // raw_rays.comp: valid pixels listed, visible rays
#define COUNTER_RAW_VISIBLE 6u
#define COUNTER_SLOTS 8u

// Specialization constants (constant_id) of the passes: the method switches of each pass's block
// below, given again at pipeline creation (src/gpu_resources.cpp specEntries) so that the shader
// compiler drops the branches a method does not take and sizes the candidate arrays for
// spatial_k. Ids are per pipeline; the block keeps every field for the host's one struct. m_init
// stays a uniform: as a constant it gained nothing on lavapipe (the loop is not unrolled), and
// each distinct value of a constant is a pipeline compiled once more (cold: ~2 s a pass there).
#define SPEC_ENABLE_INITIAL_VISIBILITY 0  // InitialSamplingParams
#define SPEC_DISCARD_INVISIBLE_INITIAL 1
#define SPEC_ENABLE_TEMPORAL 0            // TemporalParams
#define SPEC_TEMPORAL_MIS 1
#define SPEC_TEMPORAL_COMBINE 2
#define SPEC_NUM_SPATIAL_SAMPLES 0        // SpatialParams
#define SPEC_SPATIAL_MIS 1
#define SPEC_SPATIAL_COMBINE 2
#define SPEC_SCHEDULE 3
#define SPEC_CARRY_RGB 0                  // VisibilityReuseParams
#define SPEC_TRACE_FINAL_VISIBILITY 1

// binding 0, every pass: the frame.
struct FrameConstants {
  mat4 cameraToWorld;        // column-vector, as the interchange
  mat4 cameraToCamera;       // its inverse
  mat4 prevCameraToCamera;   // the previous frame's camera (reprojection)
  float tanHalfFovY, aspect, nearClip, farClip;
  int width, height, frame, seed;
  int emitterCount, prevEmitterCount, havePrev, meshCount;
  float totalPower, vplClamp;
  int triangleCount;         // of the frame's world-space array (0: every ray misses)
  float shiftX;              // the film window's shift (aperture offsets), in half images
  float shiftY, prevTanHalfFovY, prevShiftX, prevShiftY;   // the previous frame's lens: reprojection
  int orthographic;          // parallel rays from the view window (tanHalfFovY: its half height)
  int pad2, pad3, pad4;
};

// binding 1: each pass's own block.
struct GBufferParams {
  int meshCount;
};
struct InitialSamplingParams {
  int numInitialSamples;         // m_init
  int enableInitialVisibility;   // trace V(x_q, y0)
  int discardInvisibleInitial;   // Bitterli 2020: zero W0 when occluded
};
struct TemporalParams {
  int enableTemporal;
  float maxHistoryLength;   // m_cap
  float normalThreshold;
  float depthThreshold;
  int mis;                  // MIS_*
  int combine;              // COMBINE_*
};
struct SpatialParams {
  int numSpatialSamples;    // spatial_k
  float samplingRadius;     // px
  float normalThreshold;
  float depthThreshold;
  int mis;                  // MIS_*
  int combine;              // COMBINE_*
  int schedule;             // SCHEDULE_*
  float spatialFraction;
  int maxAge;
  float maxDistance;
};
struct VisibilityReuseParams {
  int combine;                // COMBINE_*
  int carryRgb;               // tokuyoshi2024-rgb
  int traceFinalVisibility;   // restir, bitterli2020
};
struct ReferenceParams {
  int spp;
};
struct VplParams {
  int paths;       // the scene's VPL count
  uint vplSeed;    // kVplSeed (instant_radiosity.h)
  int sceneFrame;  // the scene frame (frameEmitters gets sf)
};

// push constants
struct ReferenceChunk {   // reference.comp: the samples of this dispatch
  int sampleBegin;
  int sampleEnd;
};
struct RawRays {          // raw_rays.comp: 0 lists the valid pixels, 1 traces
  int mode;
  int rayCount;
};

#ifdef __cplusplus
}  // namespace vr::gpu
#endif
#endif
