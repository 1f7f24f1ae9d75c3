#include "accel.h"

#include <algorithm>
#include <cstring>
#include <string>
#include <unordered_map>

namespace vr {
namespace {

template <typename F>
F deviceFunction(VkDevice d, const char* name) {
  auto f = reinterpret_cast<F>(vkGetDeviceProcAddr(d, name));
  if (!f) throw VulkanError(std::string(name) + " is not exported by the driver");
  return f;
}

VkDeviceSize alignUp(VkDeviceSize v, VkDeviceSize a) { return (v + a - 1) / a * a; }

constexpr uint32_t kMaxCustomIndex = (1u << 24) - 1;   // VkAccelerationStructureInstanceKHR: 24 bits
constexpr VkDeviceSize kTriangleBytes = 48;            // 3 vertices, 16-byte stride
const VkBufferUsageFlags kAccelStorage =
    VK_BUFFER_USAGE_ACCELERATION_STRUCTURE_STORAGE_BIT_KHR | VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT;
const VkBufferUsageFlags kBuildInput =
    VK_BUFFER_USAGE_ACCELERATION_STRUCTURE_BUILD_INPUT_READ_ONLY_BIT_KHR | VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT;

VkAccelerationStructureBuildGeometryInfoKHR buildInfo(VkAccelerationStructureTypeKHR type,
                                                      const VkAccelerationStructureGeometryKHR* geometry) {
  VkAccelerationStructureBuildGeometryInfoKHR info{VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_BUILD_GEOMETRY_INFO_KHR};
  info.type = type;
  info.flags = VK_BUILD_ACCELERATION_STRUCTURE_PREFER_FAST_TRACE_BIT_KHR;
  info.mode = VK_BUILD_ACCELERATION_STRUCTURE_MODE_BUILD_KHR;
  info.geometryCount = 1;
  info.pGeometries = geometry;
  return info;
}

}  // namespace

SceneAccel::SceneAccel(VulkanContext& vk, const SceneData& scene) : vk_(vk) {
  VkDevice d = vk.device;
  create_ = deviceFunction<PFN_vkCreateAccelerationStructureKHR>(d, "vkCreateAccelerationStructureKHR");
  destroy_ = deviceFunction<PFN_vkDestroyAccelerationStructureKHR>(d, "vkDestroyAccelerationStructureKHR");
  sizes_ = deviceFunction<PFN_vkGetAccelerationStructureBuildSizesKHR>(d, "vkGetAccelerationStructureBuildSizesKHR");
  build_ = deviceFunction<PFN_vkCmdBuildAccelerationStructuresKHR>(d, "vkCmdBuildAccelerationStructuresKHR");
  address_ = deviceFunction<PFN_vkGetAccelerationStructureDeviceAddressKHR>(d, "vkGetAccelerationStructureDeviceAddressKHR");

  // Local-space triangles of every mesh, in the order of triangleArray (mesh, then primitive).
  // Copies of one prototype share the bottom level of the first of them.
  uint32_t total = 0, local = 0;
  std::unordered_map<int, size_t> bottomOfPrototype;
  for (size_t m = 0; m < scene.meshes.size(); ++m) {
    uint32_t n = uint32_t(scene.meshes[m].indices.size() / 3);
    if (n > 0) {
      const int proto = scene.meshes[m].prototype;
      auto shared = proto >= 0 ? bottomOfPrototype.find(proto) : bottomOfPrototype.end();
      size_t bottom = shared != bottomOfPrototype.end() ? shared->second : bottoms_.size();
      if (bottom == bottoms_.size()) {
        Bottom b;
        b.mesh = int(m);
        b.localFirst = local;
        b.triangles = n;
        local += n;
        bottoms_.push_back(std::move(b));
        if (proto >= 0) bottomOfPrototype[proto] = bottom;
      }
      tops_.push_back({int(m), total, bottom});
    }
    total += n;
  }
  if (total > kMaxCustomIndex)
    throw VulkanError("--traversal ray-query: " + std::to_string(total) + " triangles exceed the 2^24 instance index "
                      "range (--traversal bvh-compute has no such limit)");
  localTriangles_ = vk.createBuffer(std::max<VkDeviceSize>(local, 1) * kTriangleBytes, kBuildInput, true);
  for (Bottom& b : bottoms_) {
    b.deforming = scene.meshes[b.mesh].deforming();
    writeLocalTriangles(scene, b, 0);
  }

  auto makeStructure = [&](VkAccelerationStructureTypeKHR type, const VkAccelerationStructureGeometryKHR& geometry,
                           uint32_t primitives, Buffer& storage, VkAccelerationStructureKHR& handle) {
    VkAccelerationStructureBuildGeometryInfoKHR info = buildInfo(type, &geometry);
    VkAccelerationStructureBuildSizesInfoKHR size{VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_BUILD_SIZES_INFO_KHR};
    sizes_(d, VK_ACCELERATION_STRUCTURE_BUILD_TYPE_DEVICE_KHR, &info, &primitives, &size);
    storage = vk.createBuffer(size.accelerationStructureSize, kAccelStorage, false);
    VkAccelerationStructureCreateInfoKHR ci{VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_CREATE_INFO_KHR};
    ci.buffer = storage.buffer;
    ci.size = size.accelerationStructureSize;
    ci.type = type;
    check(create_(d, &ci, nullptr, &handle), "vkCreateAccelerationStructureKHR");
    return size.buildScratchSize;
  };

  // The bottom levels are built together, each in its own part of the scratch buffer.
  VkDeviceSize scratch = 0;
  for (Bottom& b : bottoms_) {
    b.scratchOffset = scratch;
    VkDeviceSize need = makeStructure(VK_ACCELERATION_STRUCTURE_TYPE_BOTTOM_LEVEL_KHR, bottomGeometry(b), b.triangles,
                                      b.storage, b.handle);
    scratch = alignUp(scratch + need, vk.scratchAlignment);
  }
  instances_ = vk.createBuffer(std::max<size_t>(tops_.size(), 1) * sizeof(VkAccelerationStructureInstanceKHR),
                               kBuildInput, true);
  VkDeviceSize tlasScratch = makeStructure(VK_ACCELERATION_STRUCTURE_TYPE_TOP_LEVEL_KHR, topGeometry(),
                                           uint32_t(tops_.size()), tlasStorage_, tlas_);
  scratch_ = vk.createBuffer(std::max(scratch, tlasScratch) + vk.scratchAlignment,
                             VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT, false);
}

SceneAccel::~SceneAccel() {
  if (tlas_) destroy_(vk_.device, tlas_, nullptr);
  for (Bottom& b : bottoms_) {
    if (b.handle) destroy_(vk_.device, b.handle, nullptr);
    vk_.destroy(b.storage);
  }
  for (Buffer* b : {&localTriangles_, &instances_, &tlasStorage_, &scratch_}) vk_.destroy(*b);
}

void SceneAccel::writeLocalTriangles(const SceneData& scene, const Bottom& b, int frame) {
  const MeshData& m = scene.meshes[b.mesh];
  const std::vector<Vec3>& points = m.framePositions(frame);
  float* out = static_cast<float*>(localTriangles_.mapped);
  for (uint32_t t = 0; t < b.triangles; ++t)
    for (int k = 0; k < 3; ++k) {
      const Vec3& p = points[m.indices[3 * t + k]];
      float* v = out + (size_t(b.localFirst + t) * 3 + k) * 4;
      v[0] = p.x; v[1] = p.y; v[2] = p.z; v[3] = 0.0f;
    }
}

void SceneAccel::setFrame(const SceneData& scene, int frame) {
  auto* inst = static_cast<VkAccelerationStructureInstanceKHR*>(instances_.mapped);
  for (const Bottom& b : bottoms_)
    if (b.deforming) writeLocalTriangles(scene, b, frame);   // its bottom level is rebuilt (recordBuild)
  for (size_t i = 0; i < tops_.size(); ++i) {
    const Top& top = tops_[i];
    const Mat4& xf = scene.meshes[top.mesh].toWorld[frame];
    VkAccelerationStructureInstanceKHR x{};
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) x.transform.matrix[r][c] = float(xf.m[r][c]);   // row-major 3x4, column vectors
    x.instanceCustomIndex = top.firstTriangle;
    x.mask = 0xFF;
    x.flags = VK_GEOMETRY_INSTANCE_TRIANGLE_FACING_CULL_DISABLE_BIT_KHR | VK_GEOMETRY_INSTANCE_FORCE_OPAQUE_BIT_KHR;
    VkAccelerationStructureDeviceAddressInfoKHR ai{VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_DEVICE_ADDRESS_INFO_KHR};
    ai.accelerationStructure = bottoms_[top.bottom].handle;
    x.accelerationStructureReference = address_(vk_.device, &ai);
    inst[i] = x;
  }
}

VkAccelerationStructureGeometryKHR SceneAccel::bottomGeometry(const Bottom& b) const {
  VkAccelerationStructureGeometryKHR g{VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_GEOMETRY_KHR};
  g.geometryType = VK_GEOMETRY_TYPE_TRIANGLES_KHR;
  g.flags = VK_GEOMETRY_OPAQUE_BIT_KHR;
  auto& t = g.geometry.triangles;
  t.sType = VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_GEOMETRY_TRIANGLES_DATA_KHR;
  t.vertexFormat = VK_FORMAT_R32G32B32_SFLOAT;
  t.vertexData.deviceAddress = vk_.address(localTriangles_) + b.localFirst * kTriangleBytes;
  t.vertexStride = 16;
  t.maxVertex = 3 * b.triangles - 1;
  t.indexType = VK_INDEX_TYPE_NONE_KHR;
  return g;
}

VkAccelerationStructureGeometryKHR SceneAccel::topGeometry() const {
  VkAccelerationStructureGeometryKHR g{VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_GEOMETRY_KHR};
  g.geometryType = VK_GEOMETRY_TYPE_INSTANCES_KHR;
  g.flags = VK_GEOMETRY_OPAQUE_BIT_KHR;
  g.geometry.instances.sType = VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_GEOMETRY_INSTANCES_DATA_KHR;
  g.geometry.instances.arrayOfPointers = VK_FALSE;
  g.geometry.instances.data.deviceAddress = vk_.address(instances_);
  return g;
}

VkDeviceAddress SceneAccel::scratchAddress(VkDeviceSize offset) const {
  return alignUp(vk_.address(scratch_), vk_.scratchAlignment) + offset;
}

void SceneAccel::recordBuild(VkCommandBuffer cmd) {
  auto barrier = [&](VkPipelineStageFlags src, VkAccessFlags srcAccess, VkPipelineStageFlags dst, VkAccessFlags dstAccess) {
    VkMemoryBarrier b{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    b.srcAccessMask = srcAccess;
    b.dstAccessMask = dstAccess;
    vkCmdPipelineBarrier(cmd, src, dst, 0, 1, &b, 0, nullptr, 0, nullptr);
  };
  const VkPipelineStageFlags kBuild = VK_PIPELINE_STAGE_ACCELERATION_STRUCTURE_BUILD_BIT_KHR;
  const VkAccessFlags kAccelRW = VK_ACCESS_ACCELERATION_STRUCTURE_READ_BIT_KHR | VK_ACCESS_ACCELERATION_STRUCTURE_WRITE_BIT_KHR;
  // The previous frame's shaders may still read the top level being rebuilt.
  barrier(VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_READ_BIT, kBuild, kAccelRW);
  // All bottom levels the first time; after that the deforming meshes' (their points change).
  std::vector<size_t> toBuild;
  for (size_t i = 0; i < bottoms_.size(); ++i)
    if (!bottomsBuilt_ || bottoms_[i].deforming) toBuild.push_back(i);
  if (!toBuild.empty()) {
    std::vector<VkAccelerationStructureGeometryKHR> geometries;
    geometries.reserve(toBuild.size());
    std::vector<VkAccelerationStructureBuildGeometryInfoKHR> infos;
    std::vector<VkAccelerationStructureBuildRangeInfoKHR> ranges;
    for (size_t i : toBuild) geometries.push_back(bottomGeometry(bottoms_[i]));
    for (size_t j = 0; j < toBuild.size(); ++j) {
      const Bottom& b = bottoms_[toBuild[j]];
      VkAccelerationStructureBuildGeometryInfoKHR info = buildInfo(VK_ACCELERATION_STRUCTURE_TYPE_BOTTOM_LEVEL_KHR, &geometries[j]);
      info.dstAccelerationStructure = b.handle;
      info.scratchData.deviceAddress = scratchAddress(b.scratchOffset);
      infos.push_back(info);
      ranges.push_back({b.triangles, 0, 0, 0});
    }
    std::vector<const VkAccelerationStructureBuildRangeInfoKHR*> rangePointers;
    for (auto& r : ranges) rangePointers.push_back(&r);
    build_(cmd, uint32_t(infos.size()), infos.data(), rangePointers.data());
    // The top level reads the bottom ones and reuses their scratch memory.
    barrier(kBuild, kAccelRW, kBuild, kAccelRW);
  }
  bottomsBuilt_ = true;
  VkAccelerationStructureGeometryKHR g = topGeometry();
  VkAccelerationStructureBuildGeometryInfoKHR info = buildInfo(VK_ACCELERATION_STRUCTURE_TYPE_TOP_LEVEL_KHR, &g);
  info.dstAccelerationStructure = tlas_;
  info.scratchData.deviceAddress = scratchAddress(0);
  VkAccelerationStructureBuildRangeInfoKHR range{uint32_t(tops_.size()), 0, 0, 0};
  const VkAccelerationStructureBuildRangeInfoKHR* rangePointer = &range;
  build_(cmd, 1, &info, &rangePointer);
  barrier(kBuild, VK_ACCESS_ACCELERATION_STRUCTURE_WRITE_BIT_KHR, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
          VK_ACCESS_ACCELERATION_STRUCTURE_READ_BIT_KHR);
}

}  // namespace vr
