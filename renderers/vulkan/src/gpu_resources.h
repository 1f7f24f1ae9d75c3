// What a Vulkan sequence creates once: the buffers of every binding (device-side, their staging
// twins and the read-back buffers), one descriptor set per pass, the passes' parameter blocks
// (constant over the sequence), the command buffer, fence and timestamp pool; the compute
// pipelines of the passes the method runs come from the process's PipelineCache. Per-frame data goes through
// gpu_upload.h; the passes are recorded by pass_recorder.h.
#pragma once
#include <memory>
#include <vector>

#include "accel.h"
#include "gpu_bindings.h"
#include "job_phases.h"
#include "pipeline_cache.h"
#include "job_cli.h"
#include "scene_io.h"
#include "vk_context.h"

namespace vr {

// The sizes and switches a sequence is fixed to.
struct SequenceShape {
  int width = 0, height = 0;
  size_t pixels = 0;
  size_t triangleCount = 0, meshCount = 0;
  size_t emitterCount = 0;      // the scene's own emitters
  int vplPaths = 0;             // instant radiosity light paths (0: none)
  size_t emitterCapacity = 0;   // the scene's emitters and every VPL the paths may deposit
  size_t environmentFloats = 0;
  bool animated = false, reference = false, rayQuery = false, rawRays = false, timestamps = false;
  bool cpuDevice = false;       // lavapipe: a submission per pass, each pass's CPU time recorded
  int spp = 0;
  uint32_t groupsX = 0, groupsY = 0;   // a per-pixel pass's dispatch (8 x 8 workgroups)

  static SequenceShape of(const VulkanContext& vk, const SceneData& scene, const RenderSettings& settings);
  // The passes a frame records, in order (gbuffer -> reference, or gbuffer -> ... -> shade).
  std::vector<Pass> framePasses() const;
};

// The Vulkan objects, destroyed in reverse order of use; a base of GpuResources, so that they
// are destroyed also when GpuResources' constructor throws half-way.
struct GpuObjects {
  VulkanContext& vk;
  Buffer buffers[kBindings];   // device-side (frame/pass UBOs, albedo and dome texels are host-visible)
  Buffer staging[kBindings];   // uploads (nodes .. prevEmitters)
  Buffer readColor, readAux, readVariance, readCounters, readVpl;
  Buffer readGbuf;   // the G-buffer, for the frame's albedo and normal aux images
  // The layouts and pipelines belong to the process's PipelineCache (shared by the jobs of a list).
  VkDescriptorSetLayout setLayout = VK_NULL_HANDLE;
  VkPipelineLayout pipelineLayout = VK_NULL_HANDLE;
  VkPipeline pipelines[kPassCount] = {};
  VkDescriptorPool pool = VK_NULL_HANDLE;
  VkDescriptorSet sets[kPassCount] = {};
  VkCommandPool cmdPool = VK_NULL_HANDLE;
  VkCommandBuffer cmd = VK_NULL_HANDLE;
  VkFence fence = VK_NULL_HANDLE;
  VkQueryPool queries = VK_NULL_HANDLE;
  VkDeviceSize passStride = 256;       // the parameter blocks' offsets in buffers[bPass]
  std::unique_ptr<SceneAccel> accel;   // the ray-query traversal's structures

  explicit GpuObjects(VulkanContext& v) : vk(v) {}
  ~GpuObjects();
  GpuObjects(const GpuObjects&) = delete;
  GpuObjects& operator=(const GpuObjects&) = delete;
};

struct GpuResources : GpuObjects {
  // cache: the process's pipelines (made there for this job's switches where new); phases (may
  // be null): the set-up steps timed (render.json job_ms).
  GpuResources(VulkanContext& vk, const SceneData& scene, const RenderSettings& settings, const SequenceShape& shape,
               PipelineCache& cache, JobPhases* phases = nullptr);
  // Pass p's parameter block (host-visible).
  void* passBlock(Pass p) const { return static_cast<char*>(buffers[bPass].mapped) + passStride * p; }

 private:
  void createBuffers(const SceneData& scene, const SequenceShape& shape);
  void createPipelines(const SequenceShape& shape, PipelineCache& cache);
  void createDescriptorSets(const SequenceShape& shape);
  void writePassParams(const RenderSettings& settings, const SequenceShape& shape);
  void createCommands(const SequenceShape& shape);
};

}  // namespace vr
