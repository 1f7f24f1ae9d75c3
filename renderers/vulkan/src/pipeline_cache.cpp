#include "pipeline_cache.h"

#include <cstring>
#include <string>

#include "shaders_spv.h"

namespace vr {
namespace {

struct Spirv {
  const uint32_t* code;
  size_t bytes;
};

// Each pass is compiled twice (CMakeLists.txt): <pass>_spv walks the host BVH, <pass>_rq_spv
// uses ray query (VR_RAY_QUERY, shaders/trace.glsl).
Spirv passSpirv(Pass p, bool rayQuery) {
#define VR_SPIRV(pass) (rayQuery ? Spirv{pass##_rq_spv, sizeof(pass##_rq_spv)} : Spirv{pass##_spv, sizeof(pass##_spv)})
  const Spirv spirv[kPassCount] = {VR_SPIRV(gbuffer), VR_SPIRV(initial), VR_SPIRV(temporal), VR_SPIRV(spatial),
                                   VR_SPIRV(shade),   VR_SPIRV(reference), VR_SPIRV(vpl),      VR_SPIRV(raw_rays)};
#undef VR_SPIRV
  return spirv[p];
}

}  // namespace

VkDescriptorType descriptorType(uint32_t binding) {
  return binding <= bPass ? VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER
         : binding == bAccel ? VK_DESCRIPTOR_TYPE_ACCELERATION_STRUCTURE_KHR
                             : VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
}

PipelineCache::PipelineCache(VulkanContext& vk) : vk_(vk), rayQuery_(vk.traversal == Traversal::RayQuery) {
  try {
    createLayouts();
  } catch (...) {   // the destructor does not run for a constructor that throws
    if (setLayout_) vkDestroyDescriptorSetLayout(vk_.device, setLayout_, nullptr);
    throw;
  }
}

PipelineCache::~PipelineCache() {
  VkDevice d = vk_.device;
  for (auto& entry : pipelines_) vkDestroyPipeline(d, entry.second, nullptr);
  if (layout_) vkDestroyPipelineLayout(d, layout_, nullptr);
  if (setLayout_) vkDestroyDescriptorSetLayout(d, setLayout_, nullptr);
}

// One descriptor set layout and push-constant range for all passes.
void PipelineCache::createLayouts() {
  VkDevice dev = vk_.device;
  const uint32_t bindingCount = kBindings + (rayQuery_ ? 1 : 0);
  std::vector<VkDescriptorSetLayoutBinding> bindings(bindingCount);
  for (uint32_t b = 0; b < bindingCount; ++b) {
    bindings[b].binding = b;
    bindings[b].descriptorType = descriptorType(b);
    bindings[b].descriptorCount = 1;
    bindings[b].stageFlags = VK_SHADER_STAGE_COMPUTE_BIT;
  }
  VkDescriptorSetLayoutCreateInfo li{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
  li.bindingCount = bindingCount;
  li.pBindings = bindings.data();
  check(vkCreateDescriptorSetLayout(dev, &li, nullptr, &setLayout_), "vkCreateDescriptorSetLayout");
  VkPipelineLayoutCreateInfo pli{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
  pli.setLayoutCount = 1;
  pli.pSetLayouts = &setLayout_;
  VkPushConstantRange chunkRange{VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(gpu::ReferenceChunk)};   // reference.comp, raw_rays.comp
  pli.pushConstantRangeCount = 1;
  pli.pPushConstantRanges = &chunkRange;
  check(vkCreatePipelineLayout(dev, &pli, nullptr, &layout_), "vkCreatePipelineLayout");
}

VkPipeline PipelineCache::pipeline(Pass p, const std::vector<VkSpecializationMapEntry>& entries, const void* data,
                                   size_t bytes) {
  std::vector<int32_t> values;
  for (const VkSpecializationMapEntry& e : entries) {
    int32_t v = 0;
    std::memcpy(&v, static_cast<const char*>(data) + e.offset, sizeof v);   // every SPEC_* is an int
    values.push_back(v);
  }
  auto key = std::make_pair(p, std::move(values));
  auto found = pipelines_.find(key);
  if (found != pipelines_.end()) {
    ++reused_;
    return found->second;
  }
  VkSpecializationInfo spec{uint32_t(entries.size()), entries.data(), bytes, data};
  VkPipeline made = create(p, entries.empty() ? nullptr : &spec);
  pipelines_.emplace(std::move(key), made);
  ++made_;
  return made;
}

VkPipeline PipelineCache::create(Pass p, const VkSpecializationInfo* spec) {
  VkDevice dev = vk_.device;
  const Spirv spirv = passSpirv(p, rayQuery_);
  VkShaderModule mod = vk_.shaderModule(spirv.code, spirv.bytes);
  VkComputePipelineCreateInfo ci{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
  ci.stage.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO;
  ci.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
  ci.stage.module = mod;
  ci.stage.pName = "main";
  ci.stage.pSpecializationInfo = spec;
  ci.layout = layout_;
  VkPipeline pipeline = VK_NULL_HANDLE;
  VkResult res = vkCreateComputePipelines(dev, VK_NULL_HANDLE, 1, &ci, nullptr, &pipeline);
  vkDestroyShaderModule(dev, mod, nullptr);
  check(res, (std::string("vkCreateComputePipelines (") + kPassNames[p] + ")").c_str());
  return pipeline;
}

}  // namespace vr
