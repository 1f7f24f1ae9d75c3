// The Vulkan passes' parameter blocks, one definition read by the C++ host and by every GLSL
// pass alike (as RTXDI's parameter header): src/gpu_frame_loop.cpp fills these structs, each
// pass declares `layout(std140, binding = 1) uniform <Name>Block { <Name> P; };`, so the two
// sides cannot drift apart. A struct per pass, fields named for what they switch. Scalars only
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
#define ENVIRONMENT_BINDING 21   // dome texels (shaders/common.glsl), 2 vec4 a texel
#define ACCEL_BINDING 22         // the ray-query traversal's top level (shaders/ray_query.glsl)
#define ALBEDO_MESH_WORDS 4
#define ALBEDO_TEXTURE_WORDS 4
#define WRAP_REPEAT 0   // native_common/scene_io.h WrapMode, pipeline/ir.py WRAP_MODES
#define WRAP_CLAMP 1
#define WRAP_MIRROR 2
#define WRAP_BLACK 3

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
  int pad1;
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
