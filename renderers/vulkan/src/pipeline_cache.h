// The compute pipelines of a process, made once per device and reused by every job of a job list
// (`--jobs`): on lavapipe making one costs ~80 ms of CPU even when Mesa's shader cache has it
// (SPIR-V to NIR, NIR passes, llvmpipe's state), ~0.4 s a job for its five passes. A pipeline is
// keyed by its pass and the values of its specialization constants (gpu_params.h SPEC_*: the
// method's switches), so two jobs of one method, or two methods with the same switches for a
// pass, share it. One descriptor set layout and pipeline layout for all (shaders/common.glsl).
#pragma once
#include <map>
#include <utility>
#include <vector>

#include "gpu_bindings.h"
#include "vk_context.h"

namespace vr {

// The descriptor type of a binding of shaders/common.glsl (bAccel: the acceleration structure).
VkDescriptorType descriptorType(uint32_t binding);

class PipelineCache {
 public:
  // The layouts are made now; the ray-query build has the acceleration structure binding.
  explicit PipelineCache(VulkanContext& vk);
  ~PipelineCache();
  PipelineCache(const PipelineCache&) = delete;
  PipelineCache& operator=(const PipelineCache&) = delete;

  VkDescriptorSetLayout setLayout() const { return setLayout_; }
  VkPipelineLayout layout() const { return layout_; }
  // Pass p's pipeline with the specialization constants `entries` read from `data` (the pass's
  // parameter block, `bytes` long); made on the first request for these values.
  VkPipeline pipeline(Pass p, const std::vector<VkSpecializationMapEntry>& entries, const void* data, size_t bytes);
  // Pipelines made and requests answered from the cache so far.
  int made() const { return made_; }
  int reused() const { return reused_; }

 private:
  VulkanContext& vk_;
  bool rayQuery_;
  VkDescriptorSetLayout setLayout_ = VK_NULL_HANDLE;
  VkPipelineLayout layout_ = VK_NULL_HANDLE;
  std::map<std::pair<Pass, std::vector<int32_t>>, VkPipeline> pipelines_;
  int made_ = 0, reused_ = 0;

  void createLayouts();
  VkPipeline create(Pass p, const VkSpecializationInfo* spec);
};

}  // namespace vr
