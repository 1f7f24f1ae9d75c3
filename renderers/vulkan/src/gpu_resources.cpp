#include "gpu_resources.h"

#include <algorithm>
#include <cstddef>
#include <cstring>
#include <string>

#include "albedo_upload.h"

namespace vr {
namespace {

// The bytes of a storage binding: its element count times gpu_params.h's layout (at least one
// element, Vulkan has no empty buffers).
VkDeviceSize bindingBytes(Binding b, const SequenceShape& s) {
  const size_t N = s.pixels, emitters = std::max<size_t>(1, s.emitterCapacity);
  switch (b) {
    case bNodes: return std::max<size_t>(1, 2 * s.triangleCount) * BVH_NODE_VEC4S * kVec4Bytes;   // < 2 nodes a triangle
    case bTris: return std::max<size_t>(1, s.triangleCount) * TRIANGLE_VEC4S * kVec4Bytes;
    case bMeshes: return std::max<size_t>(1, s.meshCount) * MESH_VEC4S * kVec4Bytes;
    case bEmitters:
    case bPrevEmitters: return emitters * EMITTER_VEC4S * kVec4Bytes;
    case bAlias: return emitters * ALIAS_FLOATS * sizeof(float);
    case bGbuf:
    case bGbufPrev: return N * GBUFFER_TEXEL_VEC4S * kVec4Bytes;
    case bResCanonical:
    case bResTemporal:
    case bResSpatial:
    case bResStored: return N * RESERVOIR_VEC4S * kVec4Bytes;
    case bOutColor:
    case bOutAux: return N * OUTPUT_TEXEL_VEC4S * kVec4Bytes;
    case bOutVariance: return s.reference ? N * OUTPUT_TEXEL_VEC4S * kVec4Bytes : 16;
    case bCounters: return kCounterBytes;
    case bVplOut: return std::max<size_t>(1, size_t(s.vplPaths)) * VPL_OUT_VEC4S * kVec4Bytes;
    case bRawPixels: return s.rawRays ? N * sizeof(int32_t) : 16;
    case bEnvironment: return std::max<size_t>(1, s.environmentFloats) * sizeof(float);
    default: return 0;   // the uniform blocks and the albedo: sized where they are made
  }
}

// Pass p's specialization constants (gpu_params.h SPEC_*): int fields of its parameter block,
// read from the block as written (writePassParams), so one struct feeds the uniform and the
// pipeline. A pass without switches has none.
std::vector<VkSpecializationMapEntry> specEntries(Pass p) {
  auto field = [](uint32_t id, size_t offset) { return VkSpecializationMapEntry{id, uint32_t(offset), sizeof(int32_t)}; };
  switch (p) {
    case kInitial:
      return {field(SPEC_ENABLE_INITIAL_VISIBILITY, offsetof(gpu::InitialSamplingParams, enableInitialVisibility)),
              field(SPEC_DISCARD_INVISIBLE_INITIAL, offsetof(gpu::InitialSamplingParams, discardInvisibleInitial))};
    case kTemporal:
      return {field(SPEC_ENABLE_TEMPORAL, offsetof(gpu::TemporalParams, enableTemporal)),
              field(SPEC_TEMPORAL_MIS, offsetof(gpu::TemporalParams, mis)),
              field(SPEC_TEMPORAL_COMBINE, offsetof(gpu::TemporalParams, combine))};
    case kSpatial:
      return {field(SPEC_NUM_SPATIAL_SAMPLES, offsetof(gpu::SpatialParams, numSpatialSamples)),
              field(SPEC_SPATIAL_MIS, offsetof(gpu::SpatialParams, mis)),
              field(SPEC_SPATIAL_COMBINE, offsetof(gpu::SpatialParams, combine)),
              field(SPEC_SCHEDULE, offsetof(gpu::SpatialParams, schedule))};
    case kShade:
      return {field(SPEC_CARRY_RGB, offsetof(gpu::VisibilityReuseParams, carryRgb)),
              field(SPEC_TRACE_FINAL_VISIBILITY, offsetof(gpu::VisibilityReuseParams, traceFinalVisibility))};
    default: return {};
  }
}

VkDeviceSize passBlockBytes(Pass p) {
  const VkDeviceSize sizes[kPassCount] = {sizeof(gpu::GBufferParams),        sizeof(gpu::InitialSamplingParams),
                                          sizeof(gpu::TemporalParams),       sizeof(gpu::SpatialParams),
                                          sizeof(gpu::VisibilityReuseParams), sizeof(gpu::ReferenceParams),
                                          sizeof(gpu::VplParams),            16};
  return (sizes[p] + 15) / 16 * 16;
}

}  // namespace

SequenceShape SequenceShape::of(const VulkanContext& vk, const SceneData& scene, const RenderSettings& settings) {
  SequenceShape s;
  s.width = scene.width;
  s.height = scene.height;
  s.pixels = size_t(scene.width) * scene.height;
  for (const MeshData& m : scene.meshes) {
    s.triangleCount += m.indices.size() / 3;
    s.animated = s.animated || m.animated();
  }
  s.meshCount = scene.meshes.size();
  s.emitterCount = size_t(scene.emitterCount);
  s.vplPaths = std::max(0, scene.vplCount);
  s.emitterCapacity = s.emitterCount + size_t(s.vplPaths);
  s.environmentFloats = scene.environment.size();
  s.reference = settings.params.reference;
  s.rayQuery = vk.traversal == Traversal::RayQuery;
  s.rawRays = settings.rawRayBaseline;
  s.timestamps = vk.timestampValidBits > 0;
  s.cpuDevice = vk.properties.deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU;
  s.spp = settings.spp;
  s.groupsX = uint32_t((scene.width + 7) / 8);
  s.groupsY = uint32_t((scene.height + 7) / 8);
  return s;
}

std::vector<Pass> SequenceShape::framePasses() const {
  return reference ? std::vector<Pass>{kGBuffer, kReference}
                   : std::vector<Pass>{kGBuffer, kInitial, kTemporal, kSpatial, kShade};
}

GpuObjects::~GpuObjects() {
  VkDevice d = vk.device;
  vkDeviceWaitIdle(d);
  accel.reset();
  for (auto& b : buffers) vk.destroy(b);
  for (auto& b : staging) vk.destroy(b);
  for (Buffer* b : {&readColor, &readAux, &readVariance, &readCounters, &readVpl, &readGbuf}) vk.destroy(*b);
  if (pool) vkDestroyDescriptorPool(d, pool, nullptr);
  if (queries) vkDestroyQueryPool(d, queries, nullptr);
  if (fence) vkDestroyFence(d, fence, nullptr);
  if (cmdPool) vkDestroyCommandPool(d, cmdPool, nullptr);
}

GpuResources::GpuResources(VulkanContext& v, const SceneData& scene, const RenderSettings& settings,
                           const SequenceShape& shape, PipelineCache& cache, JobPhases* phases)
    : GpuObjects(v) {
  {
    PhaseScope t(phases, "buffers");
    createBuffers(scene, shape);
  }
  writePassParams(settings, shape);   // before the pipelines: their specialization constants
  {
    PhaseScope t(phases, "pipelines");
    createPipelines(shape, cache);
  }
  PhaseScope t(phases, "descriptors");
  createDescriptorSets(shape);
  createCommands(shape);
}

void GpuResources::createBuffers(const SceneData& scene, const SequenceShape& shape) {
  const VkBufferUsageFlags storage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT |
                                     VK_BUFFER_USAGE_TRANSFER_SRC_BIT;
  passStride = std::max<VkDeviceSize>(256, vk.properties.limits.minUniformBufferOffsetAlignment);
  buffers[bFrame] = vk.createBuffer(sizeof(gpu::FrameConstants), VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT, true);
  buffers[bPass] = vk.createBuffer(passStride * kPassCount, VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT, true);
  for (int b = bNodes; b < bAlbedo; ++b) buffers[b] = vk.createBuffer(bindingBytes(Binding(b), shape), storage, false);
  {
    // Constant over the sequence: written once into a host-visible buffer (no staging copy).
    const std::vector<float> albedo = packAlbedo(scene);
    buffers[bAlbedo] = vk.createBuffer(albedo.size() * sizeof(float), storage, true);
    std::memcpy(buffers[bAlbedo].mapped, albedo.data(), albedo.size() * sizeof(float));
  }
  // The dome texels never change: written once into their host-visible buffer.
  buffers[bEnvironment] = vk.createBuffer(bindingBytes(bEnvironment, shape), storage, true);
  if (!scene.environment.empty())
    std::memcpy(buffers[bEnvironment].mapped, scene.environment.data(), scene.environment.size() * sizeof(float));
  if (shape.rayQuery) accel = std::make_unique<SceneAccel>(vk, scene);
  for (int b = bNodes; b <= bPrevEmitters; ++b)
    staging[b] = vk.createBuffer(bindingBytes(Binding(b), shape), VK_BUFFER_USAGE_TRANSFER_SRC_BIT, true);
  const VkDeviceSize outputBytes = bindingBytes(bOutColor, shape);
  readColor = vk.createBuffer(outputBytes, VK_BUFFER_USAGE_TRANSFER_DST_BIT, true);
  readAux = vk.createBuffer(outputBytes, VK_BUFFER_USAGE_TRANSFER_DST_BIT, true);
  readGbuf = vk.createBuffer(bindingBytes(bGbuf, shape), VK_BUFFER_USAGE_TRANSFER_DST_BIT, true);
  if (shape.reference) readVariance = vk.createBuffer(outputBytes, VK_BUFFER_USAGE_TRANSFER_DST_BIT, true);
  readCounters = vk.createBuffer(kCounterBytes, VK_BUFFER_USAGE_TRANSFER_DST_BIT, true);
  if (shape.vplPaths > 0)
    readVpl = vk.createBuffer(size_t(shape.vplPaths) * VPL_OUT_VEC4S * kVec4Bytes, VK_BUFFER_USAGE_TRANSFER_DST_BIT, true);
}

// A pipeline for each pass the method runs, specialized for the method's switches (the VPL pass in
// its own submission before the frame, raw rays in one after it), from the process's cache.
void GpuResources::createPipelines(const SequenceShape& shape, PipelineCache& cache) {
  setLayout = cache.setLayout();
  pipelineLayout = cache.layout();
  std::vector<Pass> compiled = shape.framePasses();
  if (shape.vplPaths > 0) compiled.push_back(kVpl);
  if (shape.rawRays) compiled.push_back(kRawRays);
  for (Pass p : compiled) pipelines[p] = cache.pipeline(p, specEntries(p), passBlock(p), passBlockBytes(p));
}

// A set per pass: every buffer whole, binding 1 the pass's own parameter block.
void GpuResources::createDescriptorSets(const SequenceShape& shape) {
  VkDevice dev = vk.device;
  VkDescriptorPoolSize poolSizes[3] = {{VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, 2 * kPassCount},
                                       {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, (kBindings - 2) * kPassCount},
                                       {VK_DESCRIPTOR_TYPE_ACCELERATION_STRUCTURE_KHR, kPassCount}};
  VkDescriptorPoolCreateInfo dpi{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
  dpi.maxSets = kPassCount;
  dpi.poolSizeCount = shape.rayQuery ? 3 : 2;
  dpi.pPoolSizes = poolSizes;
  check(vkCreateDescriptorPool(dev, &dpi, nullptr, &pool), "vkCreateDescriptorPool");
  std::vector<VkDescriptorSetLayout> layouts(kPassCount, setLayout);
  VkDescriptorSetAllocateInfo dai{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
  dai.descriptorPool = pool;
  dai.descriptorSetCount = kPassCount;
  dai.pSetLayouts = layouts.data();
  check(vkAllocateDescriptorSets(dev, &dai, sets), "vkAllocateDescriptorSets");
  for (int p = 0; p < kPassCount; ++p) {
    VkDescriptorBufferInfo infos[kBindings];
    VkWriteDescriptorSet writes[kBindings];
    for (int b = 0; b < kBindings; ++b) {
      infos[b] = {buffers[b].buffer, 0, VK_WHOLE_SIZE};
      if (b == bPass) infos[b] = {buffers[b].buffer, passStride * p, passBlockBytes(Pass(p))};
      writes[b] = VkWriteDescriptorSet{VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
      writes[b].dstSet = sets[p];
      writes[b].dstBinding = uint32_t(b);
      writes[b].descriptorCount = 1;
      writes[b].descriptorType = descriptorType(uint32_t(b));
      writes[b].pBufferInfo = &infos[b];
    }
    vkUpdateDescriptorSets(dev, kBindings, writes, 0, nullptr);
    if (shape.rayQuery) {
      VkAccelerationStructureKHR tlas = accel->topLevel();
      VkWriteDescriptorSetAccelerationStructureKHR as{VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET_ACCELERATION_STRUCTURE_KHR};
      as.accelerationStructureCount = 1;
      as.pAccelerationStructures = &tlas;
      VkWriteDescriptorSet w{VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
      w.pNext = &as;
      w.dstSet = sets[p];
      w.dstBinding = bAccel;
      w.descriptorCount = 1;
      w.descriptorType = VK_DESCRIPTOR_TYPE_ACCELERATION_STRUCTURE_KHR;
      vkUpdateDescriptorSets(dev, 1, &w, 0, nullptr);
    }
  }
}

// The passes' parameter blocks, constant over the sequence (the VPL pass's scene frame is set
// each frame: GpuSequence::lightPaths, src/gpu_frame_loop.cpp).
void GpuResources::writePassParams(const RenderSettings& settings, const SequenceShape& shape) {
  const RestirParams& P = settings.params;
  gpu::GBufferParams g{int(shape.meshCount)};
  gpu::InitialSamplingParams ini{P.initial.numInitialSamples, P.initial.enableInitialVisibility,
                                 P.initial.discardInvisibleInitial};
  gpu::TemporalParams tmp{P.temporal.enableTemporal, P.temporal.maxHistoryLength, P.temporal.normalThreshold,
                          P.temporal.depthThreshold, int(P.mis), int(P.visibility.combine)};
  gpu::SpatialParams sp{P.spatial.numSpatialSamples, P.spatial.samplingRadius, P.spatial.normalThreshold,
                        P.spatial.depthThreshold, int(P.mis), int(P.visibility.combine),
                        int(P.visibility.schedule), P.visibility.spatialFraction, P.visibility.maxAge,
                        P.visibility.maxDistance};
  gpu::VisibilityReuseParams vis{int(P.visibility.combine), P.visibility.carryRgb, P.visibility.traceFinalVisibility};
  gpu::ReferenceParams ref{settings.spp};
  gpu::VplParams vpl{int(shape.vplPaths), kVplSeed, 0};
  std::memcpy(passBlock(kGBuffer), &g, sizeof g);
  std::memcpy(passBlock(kInitial), &ini, sizeof ini);
  std::memcpy(passBlock(kTemporal), &tmp, sizeof tmp);
  std::memcpy(passBlock(kSpatial), &sp, sizeof sp);
  std::memcpy(passBlock(kShade), &vis, sizeof vis);
  std::memcpy(passBlock(kReference), &ref, sizeof ref);
  std::memcpy(passBlock(kVpl), &vpl, sizeof vpl);
}

void GpuResources::createCommands(const SequenceShape& shape) {
  VkDevice dev = vk.device;
  VkCommandPoolCreateInfo cpi{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  cpi.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  cpi.queueFamilyIndex = vk.queueFamily;
  check(vkCreateCommandPool(dev, &cpi, nullptr, &cmdPool), "vkCreateCommandPool");
  VkCommandBufferAllocateInfo cai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  cai.commandPool = cmdPool;
  cai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  cai.commandBufferCount = 1;
  check(vkAllocateCommandBuffers(dev, &cai, &cmd), "vkAllocateCommandBuffers");
  VkFenceCreateInfo fci{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  check(vkCreateFence(dev, &fci, nullptr, &fence), "vkCreateFence");
  if (shape.timestamps) {
    VkQueryPoolCreateInfo qpi{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
    qpi.queryType = VK_QUERY_TYPE_TIMESTAMP;
    qpi.queryCount = kFrameQueries;
    check(vkCreateQueryPool(dev, &qpi, nullptr, &queries), "vkCreateQueryPool");
  }
}

}  // namespace vr
