// The Vulkan frame's passes and the bindings every pass sees (one descriptor set layout for all
// pipelines: shaders/common.glsl), with the byte sizes of the buffer layouts of
// shaders/gpu_params.h as the host reads them. Shared by the resources, the uploads, the pass
// recorder and the read-back.
#pragma once
#include <vulkan/vulkan.h>

#include <cstddef>
#include <cstdint>

#include "gpu_params.h"
#include "restir_params.h"
#include "scene_io.h"

namespace vr {

// One compute shader each (shaders/<name>.comp), in the order a frame records them.
enum Pass { kGBuffer, kInitial, kTemporal, kSpatial, kShade, kReference, kVpl, kRawRays, kPassCount };
inline constexpr const char* kPassNames[kPassCount] = {"gbuffer", "initial", "temporal", "spatial",
                                                       "shade",   "reference", "vpl",   "raw_rays"};

// Bindings of shaders/common.glsl (bVplOut: vpl.comp, bRawPixels: raw_rays.comp's list of valid
// pixels); bAccel (shaders/ray_query.glsl) only in the ray-query build.
enum Binding {
  bFrame = 0, bPass, bNodes, bTris, bMeshes, bEmitters, bAlias, bPrevEmitters, bGbuf, bGbufPrev,
  bResCanonical, bResTemporal, bResSpatial, bResStored, bOutColor, bOutAux, bOutVariance, bCounters, bVplOut,
  bRawPixels, bAlbedo, bEnvironment, kBindings
};
inline constexpr uint32_t bAccel = kBindings;
static_assert(bFrame == BINDING_FRAME && bPass == BINDING_PASS && bNodes == BINDING_NODES && bTris == BINDING_TRIANGLES &&
                  bMeshes == BINDING_MESHES && bEmitters == BINDING_EMITTERS && bAlias == BINDING_ALIAS &&
                  bPrevEmitters == BINDING_PREV_EMITTERS && bGbuf == BINDING_GBUFFER && bGbufPrev == BINDING_GBUFFER_PREV &&
                  bResCanonical == BINDING_RES_CANONICAL && bResTemporal == BINDING_RES_TEMPORAL &&
                  bResSpatial == BINDING_RES_SPATIAL && bResStored == BINDING_RES_STORED && bOutColor == BINDING_OUT_COLOR &&
                  bOutAux == BINDING_OUT_AUX && bOutVariance == BINDING_OUT_VARIANCE && bCounters == BINDING_COUNTERS &&
                  bVplOut == BINDING_VPL_OUT && bRawPixels == BINDING_RAW_PIXELS,
              "gpu_params.h BINDING_* = the host's bindings");
static_assert(bAlbedo == ALBEDO_BINDING, "gpu_params.h ALBEDO_BINDING = the host's binding");
static_assert(bEnvironment == ENVIRONMENT_BINDING, "gpu_params.h ENVIRONMENT_BINDING = the host's binding");
static_assert(bAccel == ACCEL_BINDING, "gpu_params.h ACCEL_BINDING = the host's binding");

// gpu_params.h's layouts in bytes and floats.
inline constexpr VkDeviceSize kVec4Bytes = 4 * sizeof(float);
inline constexpr size_t kMeshFloats = 4 * MESH_VEC4S;
inline constexpr size_t kVplOutFloats = 4 * VPL_OUT_VEC4S;   // a record (kEmitterFloats) and a vec4 whose x says 'made'
inline constexpr VkDeviceSize kCounterBytes = COUNTER_SLOTS * sizeof(uint32_t);
static_assert(kEmitterFloats == 4 * EMITTER_VEC4S, "gpu_params.h EMITTER_VEC4S = scene_io.h kEmitterFloats / 4");
static_assert(ALIAS_FLOATS * sizeof(float) == sizeof(float) + sizeof(int32_t), "an alias entry: probability, index");

inline constexpr uint32_t kVplSeed = 0x5eed;   // renderers/embree/src/instant_radiosity.h: VPLs are part of the scene
inline constexpr int kReferenceChunk = 16;     // reference samples a pixel per dispatch (shaders/reference.comp: llvmpipe's loop limiter)
inline constexpr uint32_t kFrameQueries = 16;  // timestamps a frame's submission may write

// The parameter blocks, one definition with the shaders (shaders/gpu_params.h); std140 is the
// C++ layout for them (scalars after the matrices), which the sizes below pin.
static_assert(sizeof(gpu::FrameConstants) == 3 * 64 + 24 * 4, "FrameConstants: std140 layout");
static_assert(sizeof(gpu::SpatialParams) == 40 && sizeof(gpu::TemporalParams) == 24, "pass blocks: std140 layout");
static_assert(sizeof(gpu::ReferenceChunk) == sizeof(gpu::RawRays), "one push-constant range for both");
static_assert(MIS_BALANCE == int(MisMode::Balance) && MIS_PAIRWISE == int(MisMode::Pairwise) &&
              MIS_ONE_OVER_M == int(MisMode::OneOverM), "gpu_params.h MIS_* = restir_params.h MisMode");
static_assert(SCHEDULE_SPATIAL == int(RaySchedule::Spatial) && SCHEDULE_FRACTION == int(RaySchedule::Fraction) &&
              SCHEDULE_AGE == int(RaySchedule::Age), "gpu_params.h SCHEDULE_* = restir_params.h RaySchedule");
static_assert(COMBINE_NONE == int(VisibilityCombine::None) && COMBINE_SELECTED == int(VisibilityCombine::SelectedCandidate) &&
              COMBINE_WEIGHTED_AVERAGE == int(VisibilityCombine::WeightedAverage),
              "gpu_params.h COMBINE_* = restir_params.h VisibilityCombine");

}  // namespace vr
