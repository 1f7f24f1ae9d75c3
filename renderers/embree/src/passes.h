// The passes of one ReSTIR frame (docs/spec.md's frame loop), one function each, as the Vulkan
// backend has one shader each (initial.comp, temporal.comp, spatial.comp, shade.comp):
// initial RIS -> [initial ray] -> temporal reuse -> spatial reuse -> [schedule rays] -> shade.
// `reference` (reference.h) and the VPLs (instant_radiosity.h) are the other two.
#pragma once
#include <cstdint>
#include <vector>

#include "emitters.h"
#include "frame_image.h"
#include "gbuffer.h"
#include "reservoir.h"
#include "restir_params.h"
#include "scene_io.h"
#include "tracer.h"

namespace vr {

// What a frame's passes read: its camera, G-buffer and emitters.
struct FrameContext {
  Camera camera;
  GBuffer gbuffer;
  EmitterSet emitters;
};

// The inputs every pass shares; the reservoirs flow between the passes as arguments.
struct PassContext {
  const SceneData& scene;
  const FrameContext& cur;
  const Tracer& tracer;
  const RestirParams& params;
  uint32_t seed;
  int frame;   // counts sequence frames (random streams), not the stage's time codes
};

// VISREUSE_EMBREE_SCALAR_PASSES=1 runs the passes' plain per-candidate loops (the algebra as
// resampling.h states it) instead of the batched ones: the check that both give the same image.
bool scalarPasses();

// One pixel's reservoir after initial RIS (and its initial ray where the method traces one).
// Returns the shadow rays traced.
uint64_t initialPass(const PassContext& ctx, std::vector<Reservoir>& canonical);

// The previous frame a temporal pass reprojects into: its context and final reservoirs.
struct PreviousFrame {
  const FrameContext* context = nullptr;   // null on the first frame
  const std::vector<Reservoir>* stored = nullptr;
  int stageFrame = 0;                      // its time code, for object-motion reprojection
};
void temporalPass(const PassContext& ctx, const PreviousFrame& prev, const std::vector<Reservoir>& canonical,
                  std::vector<Reservoir>& temporal);

uint64_t spatialPass(const PassContext& ctx, const std::vector<Reservoir>& temporal, std::vector<Reservoir>& spatial);

// Writes the frame's image (and the aux channels of the stored reservoirs); traces the final
// visibility where the method asks for it (updating those reservoirs' vbar).
uint64_t shadePass(const PassContext& ctx, std::vector<Reservoir>& final, FrameImage& img);

// A fresh shadow ray from s to r's sample: the candidate's vbar (and RGB C) become exact at s.
void traceVisibility(Reservoir& r, const Surface& s, const EmitterSet& emitters, const Tracer& tracer,
                     int px, int py, uint64_t& rays);
// The same with r.y's contribution at s already evaluated.
void traceVisibility(Reservoir& r, const Surface& s, const LightContribution& c, const Tracer& tracer, int px,
                     int py, uint64_t& rays);

// The bare Embree loop over `count` shadow rays from the frame's G-buffer points to sampled
// light points: the ray-tracing limit the frame is compared with (--raw-ray-baseline).
double timeRawRays(const GBuffer& g, const EmitterSet& emitters, const Tracer& tracer, uint64_t count,
                   uint32_t seed, int frame);

}  // namespace vr
