#include "gpu_frame_loop.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <memory>

#include "accel.h"
#include "albedo_upload.h"
#include "bvh.h"
#include "emitters.h"
#include "gpu_params.h"
#include "shaders_spv.h"

namespace vr {
namespace {

// The parameter blocks, one definition with the shaders (shaders/gpu_params.h); std140 is the
// C++ layout for them (scalars after the matrices), which the sizes below pin.
using gpu::FrameConstants;
static_assert(sizeof(FrameConstants) == 3 * 64 + 16 * 4, "FrameConstants: std140 layout");
static_assert(sizeof(gpu::SpatialParams) == 40 && sizeof(gpu::TemporalParams) == 24, "pass blocks: std140 layout");
static_assert(MIS_BALANCE == int(MisMode::Balance) && MIS_PAIRWISE == int(MisMode::Pairwise) &&
              MIS_ONE_OVER_M == int(MisMode::OneOverM), "gpu_params.h MIS_* = restir_params.h MisMode");
static_assert(SCHEDULE_SPATIAL == int(RaySchedule::Spatial) && SCHEDULE_FRACTION == int(RaySchedule::Fraction) &&
              SCHEDULE_AGE == int(RaySchedule::Age), "gpu_params.h SCHEDULE_* = restir_params.h RaySchedule");
static_assert(COMBINE_NONE == int(VisibilityCombine::None) && COMBINE_SELECTED == int(VisibilityCombine::SelectedCandidate) &&
              COMBINE_WEIGHTED_AVERAGE == int(VisibilityCombine::WeightedAverage),
              "gpu_params.h COMBINE_* = restir_params.h VisibilityCombine");

enum Pass { kGBuffer, kInitial, kTemporal, kSpatial, kShade, kReference, kVpl, kRawRays, kPassCount };
const char* const kPassNames[kPassCount] = {"gbuffer", "initial", "temporal", "spatial", "shade", "reference", "vpl", "raw_rays"};
struct Spirv { const uint32_t* code; size_t bytes; };
// Light paths: 6 vec4 a path (the VPL record, then the valid flag); counters[4] counts them.
constexpr size_t kVplOutFloats = 36;   // a record (kEmitterFloats) and a vec4 whose x says 'made'
constexpr uint32_t kVplSeed = 0x5eed;   // renderers/embree/src/instant_radiosity.h: VPLs are part of the scene
constexpr int kCounterVpl = 4, kCounterRawPixels = 5, kCounters = 8;
// Reference samples a pixel per dispatch (see shaders/reference.comp: llvmpipe's loop limiter).
constexpr int kReferenceChunk = 16;

// Bindings of shaders/common.glsl; bAccel (shaders/ray_query.glsl) only in the ray-query build.
enum Binding {
  bFrame = 0, bPass, bNodes, bTris, bMeshes, bEmitters, bAlias, bPrevEmitters, bGbuf, bGbufPrev,
  bResCanonical, bResTemporal, bResSpatial, bResStored, bOutColor, bOutAux, bOutVariance, bCounters, bVplOut,
  bRawPixels, bAlbedo, bEnvironment, kBindings   // bRawPixels: shaders/raw_rays.comp's list of valid pixels
};
static_assert(bAlbedo == ALBEDO_BINDING, "gpu_params.h ALBEDO_BINDING = the host's binding");
static_assert(bEnvironment == ENVIRONMENT_BINDING, "gpu_params.h ENVIRONMENT_BINDING = the host's binding");
constexpr uint32_t bAccel = kBindings;
static_assert(bAccel == ACCEL_BINDING, "gpu_params.h ACCEL_BINDING = the host's binding");

void matrixToFloat(const Mat4& m, gpu::mat4& out) {   // column-major for GLSL
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) out.m[4 * c + r] = float(m.m[r][c]);
}

double hostMs(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - since).count();
}

struct GpuResources {
  VulkanContext& vk;
  Buffer buffers[kBindings];         // device-side (frame/pass UBOs are host-visible)
  Buffer staging[kBindings];         // uploads (nodes .. prevEmitters)
  Buffer readColor, readAux, readVariance, readCounters, readVpl;
  VkDescriptorSetLayout setLayout = VK_NULL_HANDLE;
  VkPipelineLayout pipelineLayout = VK_NULL_HANDLE;
  VkPipeline pipelines[kPassCount] = {};
  VkDescriptorPool pool = VK_NULL_HANDLE;
  VkDescriptorSet sets[kPassCount] = {};
  VkCommandPool cmdPool = VK_NULL_HANDLE;
  VkCommandBuffer cmd = VK_NULL_HANDLE;
  VkFence fence = VK_NULL_HANDLE;
  VkQueryPool queries = VK_NULL_HANDLE;
  VkDeviceSize passStride = 256;
  std::unique_ptr<SceneAccel> accel;   // the ray-query traversal's structures

  explicit GpuResources(VulkanContext& v) : vk(v) {}
  ~GpuResources() {
    VkDevice d = vk.device;
    vkDeviceWaitIdle(d);
    accel.reset();
    for (auto& b : buffers) vk.destroy(b);
    for (auto& b : staging) vk.destroy(b);
    for (Buffer* b : {&readColor, &readAux, &readVariance, &readCounters, &readVpl}) vk.destroy(*b);
    for (auto p : pipelines)
      if (p) vkDestroyPipeline(d, p, nullptr);
    if (pipelineLayout) vkDestroyPipelineLayout(d, pipelineLayout, nullptr);
    if (setLayout) vkDestroyDescriptorSetLayout(d, setLayout, nullptr);
    if (pool) vkDestroyDescriptorPool(d, pool, nullptr);
    if (queries) vkDestroyQueryPool(d, queries, nullptr);
    if (fence) vkDestroyFence(d, fence, nullptr);
    if (cmdPool) vkDestroyCommandPool(d, cmdPool, nullptr);
  }
};

void memoryBarrier(VkCommandBuffer cmd, VkPipelineStageFlags src, VkAccessFlags srcAccess, VkPipelineStageFlags dst,
                   VkAccessFlags dstAccess) {
  VkMemoryBarrier b{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  b.srcAccessMask = srcAccess;
  b.dstAccessMask = dstAccess;
  vkCmdPipelineBarrier(cmd, src, dst, 0, 1, &b, 0, nullptr, 0, nullptr);
}
const VkPipelineStageFlags kCompute = VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, kTransfer = VK_PIPELINE_STAGE_TRANSFER_BIT;
const VkAccessFlags kRW = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT;

void copyBuffer(VkCommandBuffer cmd, const Buffer& from, const Buffer& to, VkDeviceSize bytes) {
  if (bytes == 0) return;
  VkBufferCopy c{0, 0, bytes};
  vkCmdCopyBuffer(cmd, from.buffer, to.buffer, 1, &c);
}

}  // namespace

void renderSequenceGpu(VulkanContext& vk, const SceneData& scene, const RenderSettings& settings,
                       const GpuFrameSink& sink) {
  const RestirParams& P = settings.params;
  const bool isReference = P.reference;
  const bool rayQuery = vk.traversal == Traversal::RayQuery;
  const int W = scene.width, H = scene.height;
  const size_t N = size_t(W) * H;
  VkDevice dev = vk.device;
  GpuResources R(vk);

  size_t triangleCount = 0;
  bool animated = false;
  for (const MeshData& m : scene.meshes) {
    triangleCount += m.indices.size() / 3;
    animated = animated || m.animated();
  }
  const size_t meshCount = scene.meshes.size();
  const size_t emitterCount = size_t(scene.emitterCount);
  const int vplPaths = std::max(0, scene.vplCount);
  // Room for the scene's emitters and every VPL the light paths may deposit.
  const size_t emitterCapacity = emitterCount + size_t(vplPaths);

  // ---- buffers
  const VkBufferUsageFlags storage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT |
                                     VK_BUFFER_USAGE_TRANSFER_SRC_BIT;
  R.passStride = std::max<VkDeviceSize>(256, vk.properties.limits.minUniformBufferOffsetAlignment);
  R.buffers[bFrame] = vk.createBuffer(sizeof(FrameConstants), VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT, true);
  R.buffers[bPass] = vk.createBuffer(R.passStride * kPassCount, VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT, true);
  const VkDeviceSize sizes[kBindings] = {
      0, 0, std::max<size_t>(1, 2 * triangleCount) * 32, std::max<size_t>(1, triangleCount) * 48,
      std::max<size_t>(1, meshCount) * 160, std::max<size_t>(1, emitterCapacity) * kEmitterFloats * 4, std::max<size_t>(1, emitterCapacity) * 8,
      std::max<size_t>(1, emitterCapacity) * kEmitterFloats * 4, N * 80, N * 80, N * 48, N * 48, N * 48, N * 48, N * 16, N * 16,
      isReference ? N * 16 : 16, kCounters * 4, std::max<size_t>(1, size_t(vplPaths)) * kVplOutFloats * 4,
      settings.rawRayBaseline ? N * 4 : 16, 0, std::max<size_t>(1, scene.environment.size()) * 4};
  for (int b = bNodes; b < bAlbedo; ++b) R.buffers[b] = vk.createBuffer(sizes[b], storage, false);
  {
    // Constant over the sequence: written once into a host-visible buffer (no staging copy).
    const std::vector<float> albedo = packAlbedo(scene);
    R.buffers[bAlbedo] = vk.createBuffer(albedo.size() * sizeof(float), storage, true);
    std::memcpy(R.buffers[bAlbedo].mapped, albedo.data(), albedo.size() * sizeof(float));
  }
  // The dome texels never change: written once into their host-visible buffer.
  R.buffers[bEnvironment] = vk.createBuffer(sizes[bEnvironment], storage, true);
  if (!scene.environment.empty())
    std::memcpy(R.buffers[bEnvironment].mapped, scene.environment.data(), scene.environment.size() * sizeof(float));
  if (rayQuery) R.accel = std::make_unique<SceneAccel>(vk, scene);
  for (int b = bNodes; b <= bPrevEmitters; ++b) R.staging[b] = vk.createBuffer(sizes[b], VK_BUFFER_USAGE_TRANSFER_SRC_BIT, true);
  R.readColor = vk.createBuffer(N * 16, VK_BUFFER_USAGE_TRANSFER_DST_BIT, true);
  R.readAux = vk.createBuffer(N * 16, VK_BUFFER_USAGE_TRANSFER_DST_BIT, true);
  if (isReference) R.readVariance = vk.createBuffer(N * 16, VK_BUFFER_USAGE_TRANSFER_DST_BIT, true);
  R.readCounters = vk.createBuffer(kCounters * 4, VK_BUFFER_USAGE_TRANSFER_DST_BIT, true);
  if (vplPaths > 0) R.readVpl = vk.createBuffer(size_t(vplPaths) * kVplOutFloats * 4, VK_BUFFER_USAGE_TRANSFER_DST_BIT, true);

  // ---- descriptor layout, pipelines (only the passes this method runs)
  const uint32_t bindingCount = kBindings + (rayQuery ? 1 : 0);
  std::vector<VkDescriptorSetLayoutBinding> bindings(bindingCount);
  for (uint32_t b = 0; b < bindingCount; ++b) {
    bindings[b].binding = b;
    bindings[b].descriptorType = b <= bPass ? VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER
                                 : b == bAccel ? VK_DESCRIPTOR_TYPE_ACCELERATION_STRUCTURE_KHR
                                               : VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    bindings[b].descriptorCount = 1;
    bindings[b].stageFlags = VK_SHADER_STAGE_COMPUTE_BIT;
  }
  VkDescriptorSetLayoutCreateInfo li{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
  li.bindingCount = bindingCount;
  li.pBindings = bindings.data();
  check(vkCreateDescriptorSetLayout(dev, &li, nullptr, &R.setLayout), "vkCreateDescriptorSetLayout");
  VkPipelineLayoutCreateInfo pli{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
  pli.setLayoutCount = 1;
  pli.pSetLayouts = &R.setLayout;
  static_assert(sizeof(gpu::ReferenceChunk) == sizeof(gpu::RawRays), "one push-constant range for both");
  VkPushConstantRange chunkRange{VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(gpu::ReferenceChunk)};   // reference.comp, raw_rays.comp
  pli.pushConstantRangeCount = 1;
  pli.pPushConstantRanges = &chunkRange;
  check(vkCreatePipelineLayout(dev, &pli, nullptr, &R.pipelineLayout), "vkCreatePipelineLayout");

  // Each pass is compiled twice (CMakeLists.txt): <pass>_spv walks the host BVH, <pass>_rq_spv
  // uses ray query (VR_RAY_QUERY, shaders/trace.glsl).
#define VR_SPIRV(pass) (rayQuery ? Spirv{pass##_rq_spv, sizeof(pass##_rq_spv)} : Spirv{pass##_spv, sizeof(pass##_spv)})
  const Spirv spirv[kPassCount] = {VR_SPIRV(gbuffer), VR_SPIRV(initial), VR_SPIRV(temporal), VR_SPIRV(spatial),
                                   VR_SPIRV(shade),   VR_SPIRV(reference), VR_SPIRV(vpl),      VR_SPIRV(raw_rays)};
#undef VR_SPIRV
  std::vector<Pass> passes = isReference ? std::vector<Pass>{kGBuffer, kReference}
                                         : std::vector<Pass>{kGBuffer, kInitial, kTemporal, kSpatial, kShade};
  std::vector<Pass> compiled = passes;
  if (vplPaths > 0) compiled.push_back(kVpl);   // its own submission before the frame (host readback)
  if (settings.rawRayBaseline) compiled.push_back(kRawRays);   // a submission after the frame
  for (Pass p : compiled) {
    VkShaderModule mod = vk.shaderModule(spirv[p].code, spirv[p].bytes);
    VkComputePipelineCreateInfo ci{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
    ci.stage.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO;
    ci.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
    ci.stage.module = mod;
    ci.stage.pName = "main";
    ci.layout = R.pipelineLayout;
    VkResult res = vkCreateComputePipelines(dev, VK_NULL_HANDLE, 1, &ci, nullptr, &R.pipelines[p]);
    vkDestroyShaderModule(dev, mod, nullptr);
    check(res, (std::string("vkCreateComputePipelines (") + kPassNames[p] + ")").c_str());
  }

  VkDescriptorPoolSize poolSizes[3] = {{VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, 2 * kPassCount},
                                       {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, (kBindings - 2) * kPassCount},
                                       {VK_DESCRIPTOR_TYPE_ACCELERATION_STRUCTURE_KHR, kPassCount}};
  VkDescriptorPoolCreateInfo dpi{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
  dpi.maxSets = kPassCount;
  dpi.poolSizeCount = rayQuery ? 3 : 2;
  dpi.pPoolSizes = poolSizes;
  check(vkCreateDescriptorPool(dev, &dpi, nullptr, &R.pool), "vkCreateDescriptorPool");
  std::vector<VkDescriptorSetLayout> layouts(kPassCount, R.setLayout);
  VkDescriptorSetAllocateInfo dai{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
  dai.descriptorPool = R.pool;
  dai.descriptorSetCount = kPassCount;
  dai.pSetLayouts = layouts.data();
  check(vkAllocateDescriptorSets(dev, &dai, R.sets), "vkAllocateDescriptorSets");
  const VkDeviceSize passSizes[kPassCount] = {sizeof(gpu::GBufferParams), sizeof(gpu::InitialSamplingParams),
                                              sizeof(gpu::TemporalParams), sizeof(gpu::SpatialParams),
                                              sizeof(gpu::VisibilityReuseParams), sizeof(gpu::ReferenceParams),
                                              sizeof(gpu::VplParams), 16};
  for (int p = 0; p < kPassCount; ++p) {
    VkDescriptorBufferInfo infos[kBindings];
    VkWriteDescriptorSet writes[kBindings];
    for (int b = 0; b < kBindings; ++b) {
      infos[b] = {R.buffers[b].buffer, 0, VK_WHOLE_SIZE};
      if (b == bPass) infos[b] = {R.buffers[b].buffer, R.passStride * p, (passSizes[p] + 15) / 16 * 16};
      writes[b] = VkWriteDescriptorSet{VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
      writes[b].dstSet = R.sets[p];
      writes[b].dstBinding = uint32_t(b);
      writes[b].descriptorCount = 1;
      writes[b].descriptorType = bindings[b].descriptorType;
      writes[b].pBufferInfo = &infos[b];
    }
    vkUpdateDescriptorSets(dev, kBindings, writes, 0, nullptr);
    if (rayQuery) {
      VkAccelerationStructureKHR tlas = R.accel->topLevel();
      VkWriteDescriptorSetAccelerationStructureKHR as{VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET_ACCELERATION_STRUCTURE_KHR};
      as.accelerationStructureCount = 1;
      as.pAccelerationStructures = &tlas;
      VkWriteDescriptorSet w{VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
      w.pNext = &as;
      w.dstSet = R.sets[p];
      w.dstBinding = bAccel;
      w.descriptorCount = 1;
      w.descriptorType = VK_DESCRIPTOR_TYPE_ACCELERATION_STRUCTURE_KHR;
      vkUpdateDescriptorSets(dev, 1, &w, 0, nullptr);
    }
  }

  // ---- parameter blocks (constant over the sequence)
  {
    char* base = static_cast<char*>(R.buffers[bPass].mapped);
    gpu::GBufferParams g{int(meshCount)};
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
    std::memcpy(base + R.passStride * kGBuffer, &g, sizeof g);
    std::memcpy(base + R.passStride * kInitial, &ini, sizeof ini);
    std::memcpy(base + R.passStride * kTemporal, &tmp, sizeof tmp);
    std::memcpy(base + R.passStride * kSpatial, &sp, sizeof sp);
    std::memcpy(base + R.passStride * kShade, &vis, sizeof vis);
    std::memcpy(base + R.passStride * kReference, &ref, sizeof ref);
    gpu::VplParams vpl{int(vplPaths), kVplSeed, 0};
    std::memcpy(base + R.passStride * kVpl, &vpl, sizeof vpl);
  }

  // ---- command buffer, fence, timestamps
  VkCommandPoolCreateInfo cpi{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  cpi.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  cpi.queueFamilyIndex = vk.queueFamily;
  check(vkCreateCommandPool(dev, &cpi, nullptr, &R.cmdPool), "vkCreateCommandPool");
  VkCommandBufferAllocateInfo cai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  cai.commandPool = R.cmdPool;
  cai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  cai.commandBufferCount = 1;
  check(vkAllocateCommandBuffers(dev, &cai, &R.cmd), "vkAllocateCommandBuffers");
  VkFenceCreateInfo fci{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  check(vkCreateFence(dev, &fci, nullptr, &R.fence), "vkCreateFence");
  const uint32_t kQueries = 16;
  const bool timestamps = vk.timestampValidBits > 0;
  if (timestamps) {
    VkQueryPoolCreateInfo qpi{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
    qpi.queryType = VK_QUERY_TYPE_TIMESTAMP;
    qpi.queryCount = kQueries;
    check(vkCreateQueryPool(dev, &qpi, nullptr, &R.queries), "vkCreateQueryPool");
  }

  // ---- frames
  std::vector<float> prevRecords;
  Mat4 prevToCamera;
  int builtFrame = -1;
  std::vector<VkBufferCopy> nodeRegions, trisRegions;             // what of the node / triangle arrays changed
  // A float range [first, first + count) of an array: into its staging buffer, and onto the
  // copies the upload records. src null: the range was written into staging in place.
  auto stage = [&](Binding binding, std::vector<VkBufferCopy>& regions, const float* src, size_t first, size_t count) {
    if (count == 0) return;
    if (src) std::memcpy(static_cast<float*>(R.staging[binding].mapped) + first, src + first, count * sizeof(float));
    regions.push_back({first * sizeof(float), first * sizeof(float), count * sizeof(float)});
  };
  SplitBvh split(scene);
  const std::vector<uint32_t> firstTriangle = firstTriangles(scene);
  const uint32_t gx = uint32_t((W + 7) / 8), gy = uint32_t((H + 7) / 8);
  for (int f = 0; f < settings.frames; ++f) {
    const int sf = std::min(f, scene.frames - 1), sfPrev = std::max(0, std::min(f - 1, scene.frames - 1));
    GpuFrameStats stats;
    stats.gpuTimestamps = timestamps;
    bool uploadBvh = false, accelPending = false;
    {
      auto t0 = std::chrono::steady_clock::now();
      if (builtFrame < 0 || (animated && builtFrame != sf)) {
        trisRegions.clear();
        nodeRegions.clear();
        if (rayQuery && builtFrame >= 0) {
          // Ray query: the static meshes' triangles stand; rewrite and upload the moving ones'.
          float* staged = static_cast<float*>(R.staging[bTris].mapped);
          for (size_t m = 0; m < meshCount; ++m)
            if (scene.meshes[m].animated() && !scene.meshes[m].indices.empty()) {
              writeMeshTriangles(scene, int(m), sf, staged + 12 * size_t(firstTriangle[m]));
              stage(bTris, trisRegions, nullptr, 12 * size_t(firstTriangle[m]), 4 * scene.meshes[m].indices.size());
            }
        } else if (!rayQuery && split.useful() && builtFrame >= 0) {
          // The static subtree stands; the moving one is rebuilt, and only it is uploaded.
          std::vector<std::pair<size_t, size_t>> nodeFloats;
          std::pair<size_t, size_t> triFloats;
          const FlatBvh& b = split.update(sf, nodeFloats, triFloats);
          // (a moving subtree that is one leaf has no nodes past its root: an empty range)
          for (auto [first, count] : nodeFloats) stage(bNodes, nodeRegions, b.nodes.data(), first, count);
          stage(bTris, trisRegions, b.triangles.data(), triFloats.first, triFloats.second);
        } else {
          // Ray query: the driver builds its structure over the triangles (recordBuild below).
          // bvh-compute: the whole tree (split in a static and a moving part where that helps).
          FlatBvh built;   // split.build's tree stays in the SplitBvh: no copy of it
          const FlatBvh& b = rayQuery ? (built = triangleArray(scene, worldPositions(scene, sf)))
                             : split.useful() ? split.build(sf) : (built = buildBvh(scene, worldPositions(scene, sf)));
          stage(bNodes, nodeRegions, b.nodes.data(), 0, b.nodes.size());
          stage(bTris, trisRegions, b.triangles.data(), 0, b.triangles.size());
        }
        builtFrame = sf;
        uploadBvh = true;
      }
      stats.ms.emplace_back("bvh", hostMs(t0));
    }
    // Meshes: current world -> local (reprojection), previous local -> world, albedo, emission.
    float* mesh = static_cast<float*>(R.staging[bMeshes].mapped);
    for (size_t m = 0; m < meshCount; ++m) {
      const MeshData& md = scene.meshes[m];
      float* o = mesh + 40 * m;
      gpu::mat4 toLocal, prevToWorld;
      matrixToFloat(inverseAffine(md.toWorld[sf]), toLocal);
      matrixToFloat(md.toWorld[sfPrev], prevToWorld);
      std::memcpy(o, toLocal.m, sizeof toLocal.m);
      std::memcpy(o + 16, prevToWorld.m, sizeof prevToWorld.m);
      float extra[8] = {md.albedo.x, md.albedo.y, md.albedo.z, md.leftHanded ? 1.0f : 0.0f,
                        md.emission.x, md.emission.y, md.emission.z, 0};
      std::memcpy(o + 32, extra, sizeof extra);
    }
    Mat4 camToWorld = scene.camera.toWorld[sf];
    Mat4 camToCamera = inverseAffine(camToWorld);
    FrameConstants fc{};
    matrixToFloat(camToWorld, fc.cameraToWorld);
    matrixToFloat(camToCamera, fc.cameraToCamera);
    matrixToFloat(f > 0 ? prevToCamera : camToCamera, fc.prevCameraToCamera);
    fc.tanHalfFovY = scene.camera.tanHalfFovY;
    fc.aspect = float(W) / float(H);
    fc.nearClip = scene.camera.nearClip;
    fc.farClip = scene.camera.farClip;
    fc.width = W;
    fc.height = H;
    fc.frame = f;
    fc.seed = int32_t(settings.seed);
    fc.havePrev = f > 0 ? 1 : 0;
    fc.meshCount = int32_t(meshCount);
    fc.triangleCount = int(triangleCount);
    fc.vplClamp = scene.vplClamp;

    // The emitter records of the frame, and their alias table into the staging buffers.
    auto stageEmitters = [&](const EmitterSet& set, const std::vector<float>& recs) {
      std::memcpy(R.staging[bEmitters].mapped, recs.data(), recs.size() * sizeof(float));
      float* alias = static_cast<float*>(R.staging[bAlias].mapped);
      for (int i = 0; i < set.size(); ++i) {
        float probability = set.aliasProbabilities()[i];
        int index = set.aliasIndices()[i];
        alias[2 * i] = probability;
        std::memcpy(&alias[2 * i + 1], &index, 4);
      }
    };
    EmitterSet emitters;
    double emittersMs = 0;   // host: records, alias tables, staging (the light paths are "vpl")
    std::vector<float> records = scene.emitters[sf];
    std::vector<Emitter> list;
    {
      auto t0 = std::chrono::steady_clock::now();
      for (int i = 0; i < scene.emitterCount; ++i) list.push_back(Emitter::fromRecord(&records[size_t(i) * kEmitterFloats]));
      emitters = EmitterSet(list, scene.vplClamp, &scene.environment);
      emittersMs = hostMs(t0);
    }
    // Runs a recorded command buffer and waits: each submission's results are read at once.
    auto submitAndWait = [&](VkCommandBuffer cmd, const char* what) {
      VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
      si.commandBufferCount = 1;
      si.pCommandBuffers = &cmd;
      check(vkQueueSubmit(vk.queue, 1, &si, R.fence), (std::string("vkQueueSubmit (") + what + ")").c_str());
      check(vkWaitForFences(dev, 1, &R.fence, VK_TRUE, UINT64_MAX), (std::string("vkWaitForFences (") + what + ")").c_str());
      check(vkResetFences(dev, 1, &R.fence), "vkResetFences");
    };
    // --raw-ray-baseline: the frame's shadow-ray count traced bare (shaders/raw_rays.comp), in a
    // submission after the frame, on its G-buffer and emitters; the traced dispatch is timed.
    auto timeRawRays = [&](uint64_t rays) -> double {
      if (rays == 0) return 0.0;
      VkCommandBuffer cmd = R.cmd;
      check(vkResetCommandBuffer(cmd, 0), "vkResetCommandBuffer");
      VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
      bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
      check(vkBeginCommandBuffer(cmd, &bi), "vkBeginCommandBuffer");
      memoryBarrier(cmd, kCompute | kTransfer, VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_READ_BIT, kTransfer,
                    VK_ACCESS_TRANSFER_WRITE_BIT);
      vkCmdFillBuffer(cmd, R.buffers[bCounters].buffer, 4 * kCounterRawPixels, 8, 0);
      memoryBarrier(cmd, kTransfer, VK_ACCESS_TRANSFER_WRITE_BIT, kCompute, kRW);
      vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, R.pipelines[kRawRays]);
      vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, R.pipelineLayout, 0, 1, &R.sets[kRawRays], 0, nullptr);
      gpu::RawRays listPixels{0, 0};
      vkCmdPushConstants(cmd, R.pipelineLayout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof listPixels, &listPixels);
      vkCmdDispatch(cmd, uint32_t((N + 63) / 64), 1, 1);
      memoryBarrier(cmd, kCompute, VK_ACCESS_SHADER_WRITE_BIT, kCompute, kRW);
      if (timestamps) {
        vkCmdResetQueryPool(cmd, R.queries, 0, 2);
        vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, R.queries, 0);
      }
      gpu::RawRays trace{1, int(std::min<uint64_t>(rays, uint64_t(INT32_MAX)))};
      vkCmdPushConstants(cmd, R.pipelineLayout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof trace, &trace);
      const uint64_t groups = (uint64_t(trace.rayCount) + 63) / 64;
      const uint32_t groupsX = uint32_t(std::min<uint64_t>(groups, 65535)), groupsY = uint32_t((groups + groupsX - 1) / groupsX);
      vkCmdDispatch(cmd, groupsX, groupsY, 1);
      if (timestamps) vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, R.queries, 1);
      check(vkEndCommandBuffer(cmd), "vkEndCommandBuffer");
      auto t0 = std::chrono::steady_clock::now();
      submitAndWait(cmd, "raw rays");
      if (!timestamps) return hostMs(t0);
      uint64_t ts[2];
      check(vkGetQueryPoolResults(dev, R.queries, 0, 2, sizeof ts, ts, 8, VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT),
            "vkGetQueryPoolResults");
      const uint64_t mask = vk.timestampValidBits >= 64 ? ~0ull : ((1ull << vk.timestampValidBits) - 1);
      return double((ts[1] - ts[0]) & mask) * vk.properties.limits.timestampPeriod * 1e-6;
    };
    // Staged inputs to the device, the ray counters zeroed, after the previous frame's writes
    // (compute, transfer) and before this submission's passes read them.
    auto uploadInputs = [&](VkCommandBuffer cmd, size_t emitterCount, size_t prevEmitterCount) {
      memoryBarrier(cmd, kCompute | kTransfer, VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT,
                    kCompute | kTransfer, kRW | VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT);
      if (uploadBvh) {   // once a frame: the device buffers keep them for the frame's later submissions
        if (!nodeRegions.empty())
          vkCmdCopyBuffer(cmd, R.staging[bNodes].buffer, R.buffers[bNodes].buffer, uint32_t(nodeRegions.size()), nodeRegions.data());
        if (!trisRegions.empty())
          vkCmdCopyBuffer(cmd, R.staging[bTris].buffer, R.buffers[bTris].buffer, uint32_t(trisRegions.size()), trisRegions.data());
        uploadBvh = false;
        if (rayQuery) R.accel->setFrame(scene, builtFrame);   // the instances move; the bottom levels stay
        accelPending = rayQuery;
      }
      copyBuffer(cmd, R.staging[bMeshes], R.buffers[bMeshes], meshCount * 160);
      copyBuffer(cmd, R.staging[bEmitters], R.buffers[bEmitters], emitterCount * kEmitterFloats * 4);
      copyBuffer(cmd, R.staging[bAlias], R.buffers[bAlias], emitterCount * 8);
      if (prevEmitterCount) copyBuffer(cmd, R.staging[bPrevEmitters], R.buffers[bPrevEmitters], prevEmitterCount * kEmitterFloats * 4);
      vkCmdFillBuffer(cmd, R.buffers[bCounters].buffer, 0, VK_WHOLE_SIZE, 0);
      memoryBarrier(cmd, kTransfer, VK_ACCESS_TRANSFER_WRITE_BIT, kCompute, kRW);
    };
    // Ray query: the driver's structures over the triangles just uploaded, before any ray.
    auto buildAccel = [&](VkCommandBuffer cmd) {
      if (accelPending) R.accel->recordBuild(cmd);
      accelPending = false;
    };
    if (vplPaths > 0) {
      // Instant radiosity (instant_radiosity.cpp): the light paths sample the scene's own
      // emitters (this set), in a submission of their own; the host appends the VPLs made, in
      // path order, and rebuilds the alias table over all.
      auto t0 = std::chrono::steady_clock::now();
      stageEmitters(emitters, records);
      fc.emitterCount = emitters.size();
      fc.prevEmitterCount = emitters.size();
      fc.totalPower = emitters.totalPower();
      std::memcpy(R.buffers[bFrame].mapped, &fc, sizeof fc);
      gpu::VplParams vpl{int(vplPaths), kVplSeed, int(sf)};
      std::memcpy(static_cast<char*>(R.buffers[bPass].mapped) + R.passStride * kVpl, &vpl, sizeof vpl);
      VkCommandBuffer cmd = R.cmd;
      check(vkResetCommandBuffer(cmd, 0), "vkResetCommandBuffer");
      VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
      bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
      check(vkBeginCommandBuffer(cmd, &bi), "vkBeginCommandBuffer");
      uploadInputs(cmd, emitterCount, 0);
      buildAccel(cmd);
      vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, R.pipelines[kVpl]);
      vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, R.pipelineLayout, 0, 1, &R.sets[kVpl], 0, nullptr);
      vkCmdDispatch(cmd, uint32_t((vplPaths + 63) / 64), 1, 1);
      memoryBarrier(cmd, kCompute, VK_ACCESS_SHADER_WRITE_BIT, kTransfer, VK_ACCESS_TRANSFER_READ_BIT);
      copyBuffer(cmd, R.buffers[bVplOut], R.readVpl, size_t(vplPaths) * kVplOutFloats * 4);
      copyBuffer(cmd, R.buffers[bCounters], R.readCounters, kCounters * 4);
      memoryBarrier(cmd, kTransfer, VK_ACCESS_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
      check(vkEndCommandBuffer(cmd), "vkEndCommandBuffer");
      submitAndWait(cmd, "vpl");
      const float* out = static_cast<const float*>(R.readVpl.mapped);
      for (int i = 0; i < vplPaths; ++i) {
        const float* o = out + size_t(i) * kVplOutFloats;
        if (o[kEmitterFloats] > 0.5f) {
          list.push_back(Emitter::fromRecord(o));
          records.insert(records.end(), o, o + kEmitterFloats);
        }
      }
      emitters = EmitterSet(std::move(list), scene.vplClamp, &scene.environment);
      stats.lightPathRays = static_cast<const uint32_t*>(R.readCounters.mapped)[kCounterVpl];
      stats.ms.emplace_back("vpl", hostMs(t0));
    }
    {
      auto t0 = std::chrono::steady_clock::now();
      stageEmitters(emitters, records);
      const std::vector<float>& prev = f > 0 ? prevRecords : records;
      std::memcpy(R.staging[bPrevEmitters].mapped, prev.data(), prev.size() * sizeof(float));
      fc.prevEmitterCount = int32_t(prev.size() / kEmitterFloats);
      stats.ms.emplace_back("emitters", emittersMs + hostMs(t0));
    }
    const size_t curCount = size_t(emitters.size()), prevCount = size_t(fc.prevEmitterCount);
    prevRecords = records;
    fc.emitterCount = emitters.size();
    fc.totalPower = emitters.totalPower();
    std::memcpy(R.buffers[bFrame].mapped, &fc, sizeof fc);
    prevToCamera = camToCamera;

    // ---- record
    VkCommandBuffer cmd = R.cmd;
    check(vkResetCommandBuffer(cmd, 0), "vkResetCommandBuffer");
    VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
    bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    check(vkBeginCommandBuffer(cmd, &bi), "vkBeginCommandBuffer");
    uint32_t q = 0;
    std::vector<std::string> stamped;   // name of the interval ending at each timestamp after the first
    if (timestamps) {
      vkCmdResetQueryPool(cmd, R.queries, 0, kQueries);
      vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, R.queries, q++);
    }
    auto stamp = [&](const char* name) {
      if (timestamps) {
        vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, R.queries, q++);
        stamped.emplace_back(name);
      }
    };
    uploadInputs(cmd, curCount, prevCount);
    stamp("upload");
    if (rayQuery) {
      buildAccel(cmd);
      stamp("accel");
    }
    for (Pass p : passes) {
      vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, R.pipelines[p]);
      vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, R.pipelineLayout, 0, 1, &R.sets[p], 0, nullptr);
      if (p == kReference) {
        for (int begin = 0; begin < settings.spp; begin += kReferenceChunk) {
          gpu::ReferenceChunk chunk{begin, std::min(settings.spp, begin + kReferenceChunk)};
          vkCmdPushConstants(cmd, R.pipelineLayout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof chunk, &chunk);
          vkCmdDispatch(cmd, gx, gy, 1);
          memoryBarrier(cmd, kCompute, VK_ACCESS_SHADER_WRITE_BIT, kCompute | kTransfer, kRW | VK_ACCESS_TRANSFER_READ_BIT);
        }
      } else {
        vkCmdDispatch(cmd, gx, gy, 1);
        memoryBarrier(cmd, kCompute, VK_ACCESS_SHADER_WRITE_BIT, kCompute | kTransfer, kRW | VK_ACCESS_TRANSFER_READ_BIT);
      }
      stamp(kPassNames[p]);
    }
    // Store this frame's reservoirs and G-buffer for the next one; read the outputs back.
    copyBuffer(cmd, R.buffers[bResSpatial], R.buffers[bResStored], N * 48);
    copyBuffer(cmd, R.buffers[bGbuf], R.buffers[bGbufPrev], N * 80);
    copyBuffer(cmd, R.buffers[bOutColor], R.readColor, N * 16);
    copyBuffer(cmd, R.buffers[bOutAux], R.readAux, N * 16);
    if (isReference) copyBuffer(cmd, R.buffers[bOutVariance], R.readVariance, N * 16);
    copyBuffer(cmd, R.buffers[bCounters], R.readCounters, kCounters * 4);
    memoryBarrier(cmd, kTransfer, VK_ACCESS_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
    stamp("store");
    check(vkEndCommandBuffer(cmd), "vkEndCommandBuffer");

    auto submitted = std::chrono::steady_clock::now();
    submitAndWait(cmd, "frame");
    double wallMs = hostMs(submitted);

    if (timestamps) {
      std::vector<uint64_t> ts(q);
      check(vkGetQueryPoolResults(dev, R.queries, 0, q, ts.size() * 8, ts.data(), 8,
                                  VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT),
            "vkGetQueryPoolResults");
      const uint64_t mask = vk.timestampValidBits >= 64 ? ~0ull : ((1ull << vk.timestampValidBits) - 1);
      for (size_t k = 0; k + 1 < ts.size(); ++k)
        stats.ms.emplace_back(stamped[k], double((ts[k + 1] - ts[k]) & mask) * vk.properties.limits.timestampPeriod * 1e-6);
    } else {
      stats.ms.emplace_back("gpu", wallMs);   // no timestamps on this queue: the submission's wall time
    }

    const uint32_t* counters = static_cast<const uint32_t*>(R.readCounters.mapped);
    if (isReference) {
      stats.rays.emplace_back("reference", counters[3]);
    } else {
      stats.rays.emplace_back("initial", counters[0]);
      stats.rays.emplace_back("spatial", counters[1]);
      stats.rays.emplace_back("final", counters[2]);
    }
    if (settings.rawRayBaseline) stats.rawRayMs = timeRawRays(stats.totalShadowRays());
    FrameImage img;
    img.width = W;
    img.height = H;
    img.rgb.resize(3 * N);
    img.vbar.resize(N);
    img.weight.resize(N);
    img.confidence.resize(N);
    const float* color = static_cast<const float*>(R.readColor.mapped);
    const float* aux = static_cast<const float*>(R.readAux.mapped);
    for (size_t i = 0; i < N; ++i) {
      for (int c = 0; c < 3; ++c) img.rgb[3 * i + c] = color[4 * i + c];
      img.vbar[i] = aux[4 * i];
      img.weight[i] = aux[4 * i + 1];
      img.confidence[i] = aux[4 * i + 2];
    }
    if (isReference) {
      img.variance.resize(3 * N);
      const float* var = static_cast<const float*>(R.readVariance.mapped);
      for (size_t i = 0; i < N; ++i)
        for (int c = 0; c < 3; ++c) img.variance[3 * i + c] = var[4 * i + c];
    }
    sink(f, img, stats);
  }
}

}  // namespace vr
