// Records the Vulkan passes into a command buffer, one function per pass (the shaders'
// shaders/<pass>.comp, Embree's renderers/embree/src/<pass>_pass.cpp): each binds its pipeline
// and descriptor set, dispatches, and puts a barrier after its writes so the next pass (or the
// read-back copy) sees them.
#pragma once
#include <cstdint>

#include "gpu_resources.h"

namespace vr {

class PassRecorder {
 public:
  PassRecorder(const GpuResources& resources, const SequenceShape& shape) : R_(resources), shape_(shape) {}

  void gbuffer(VkCommandBuffer cmd) const { perPixel(cmd, kGBuffer); }
  void initial(VkCommandBuffer cmd) const { perPixel(cmd, kInitial); }
  void temporal(VkCommandBuffer cmd) const { perPixel(cmd, kTemporal); }
  void spatial(VkCommandBuffer cmd) const { perPixel(cmd, kSpatial); }
  void shade(VkCommandBuffer cmd) const { perPixel(cmd, kShade); }
  // spp samples a pixel, kReferenceChunk a dispatch.
  void reference(VkCommandBuffer cmd) const;
  // Instant radiosity: one invocation per light path, the VPL records and the counters copied to
  // their read-back buffers.
  void vpl(VkCommandBuffer cmd) const;
  // The frame's reservoirs and G-buffer kept for the next frame (the G-buffer only where this
  // frame traced one: a kept one already equals its copy), its outputs and counters copied to the
  // read-back buffers.
  void store(VkCommandBuffer cmd, bool gbufferTraced) const;
  // raw_rays.comp's list of the valid pixels (after the frame, on its G-buffer).
  void rawRayPixels(VkCommandBuffer cmd) const;
  // rays shadow rays traced bare from those pixels (after rawRayPixels, its pipeline bound).
  void rawRays(VkCommandBuffer cmd, uint64_t rays) const;

 private:
  const GpuResources& R_;
  const SequenceShape& shape_;

  void bind(VkCommandBuffer cmd, Pass p) const;
  void perPixel(VkCommandBuffer cmd, Pass p) const;
};

}  // namespace vr
