#include "accel.h"

#include <cstring>
#include <string>

namespace vr {
namespace {

template <typename F>
F deviceFunction(VkDevice d, const char* name) {
  auto f = reinterpret_cast<F>(vkGetDeviceProcAddr(d, name));
  if (!f) throw VulkanError(std::string(name) + " is not exported by the driver");
  return f;
}

VkDeviceSize alignUp(VkDeviceSize v, VkDeviceSize a) { return (v + a - 1) / a * a; }

const VkBufferUsageFlags kAccelStorage =
    VK_BUFFER_USAGE_ACCELERATION_STRUCTURE_STORAGE_BIT_KHR | VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT;

}  // namespace

SceneAccel::SceneAccel(VulkanContext& vk, const Buffer& triangles, uint32_t triangleCount)
    : vk_(vk), triangles_(triangles), triangleCount_(triangleCount) {
  VkDevice d = vk.device;
  create_ = deviceFunction<PFN_vkCreateAccelerationStructureKHR>(d, "vkCreateAccelerationStructureKHR");
  destroy_ = deviceFunction<PFN_vkDestroyAccelerationStructureKHR>(d, "vkDestroyAccelerationStructureKHR");
  sizes_ = deviceFunction<PFN_vkGetAccelerationStructureBuildSizesKHR>(d, "vkGetAccelerationStructureBuildSizesKHR");
  build_ = deviceFunction<PFN_vkCmdBuildAccelerationStructuresKHR>(d, "vkCmdBuildAccelerationStructuresKHR");
  address_ = deviceFunction<PFN_vkGetAccelerationStructureDeviceAddressKHR>(d, "vkGetAccelerationStructureDeviceAddressKHR");

  auto makeStructure = [&](VkAccelerationStructureTypeKHR type, const VkAccelerationStructureGeometryKHR& geometry,
                           uint32_t primitives, Buffer& storage, VkAccelerationStructureKHR& handle) {
    VkAccelerationStructureBuildGeometryInfoKHR info{VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_BUILD_GEOMETRY_INFO_KHR};
    info.type = type;
    info.flags = VK_BUILD_ACCELERATION_STRUCTURE_PREFER_FAST_TRACE_BIT_KHR;
    info.mode = VK_BUILD_ACCELERATION_STRUCTURE_MODE_BUILD_KHR;
    info.geometryCount = 1;
    info.pGeometries = &geometry;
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

  // One instance of the bottom level (none in a scene without triangles: an empty top level
  // misses every ray).
  instances_ = vk.createBuffer(sizeof(VkAccelerationStructureInstanceKHR),
                               VK_BUFFER_USAGE_ACCELERATION_STRUCTURE_BUILD_INPUT_READ_ONLY_BIT_KHR |
                                   VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT,
                               true);
  if (triangleCount_ > 0) {
    blasScratch_ = makeStructure(VK_ACCELERATION_STRUCTURE_TYPE_BOTTOM_LEVEL_KHR, blasGeometry(), triangleCount_,
                                 blasBuffer_, blas_);
    VkAccelerationStructureDeviceAddressInfoKHR ai{VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_DEVICE_ADDRESS_INFO_KHR};
    ai.accelerationStructure = blas_;
    VkAccelerationStructureInstanceKHR inst{};
    inst.transform.matrix[0][0] = inst.transform.matrix[1][1] = inst.transform.matrix[2][2] = 1.0f;
    inst.mask = 0xFF;
    inst.flags = VK_GEOMETRY_INSTANCE_TRIANGLE_FACING_CULL_DISABLE_BIT_KHR | VK_GEOMETRY_INSTANCE_FORCE_OPAQUE_BIT_KHR;
    inst.accelerationStructureReference = address_(d, &ai);
    std::memcpy(instances_.mapped, &inst, sizeof inst);
  }
  tlasScratch_ = makeStructure(VK_ACCELERATION_STRUCTURE_TYPE_TOP_LEVEL_KHR, tlasGeometry(), triangleCount_ > 0 ? 1 : 0,
                               tlasBuffer_, tlas_);
  scratch_ = vk.createBuffer(std::max(blasScratch_, tlasScratch_) + vk.scratchAlignment,
                             VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT, false);
}

SceneAccel::~SceneAccel() {
  if (tlas_) destroy_(vk_.device, tlas_, nullptr);
  if (blas_) destroy_(vk_.device, blas_, nullptr);
  for (Buffer* b : {&blasBuffer_, &tlasBuffer_, &scratch_, &instances_}) vk_.destroy(*b);
}

VkAccelerationStructureGeometryKHR SceneAccel::blasGeometry() const {
  VkAccelerationStructureGeometryKHR g{VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_GEOMETRY_KHR};
  g.geometryType = VK_GEOMETRY_TYPE_TRIANGLES_KHR;
  g.flags = VK_GEOMETRY_OPAQUE_BIT_KHR;
  auto& t = g.geometry.triangles;
  t.sType = VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_GEOMETRY_TRIANGLES_DATA_KHR;
  t.vertexFormat = VK_FORMAT_R32G32B32_SFLOAT;
  t.vertexData.deviceAddress = triangles_.buffer ? vk_.address(triangles_) : 0;
  t.vertexStride = 16;   // vec4: xyz, then the mesh / primitive bits the shaders read
  t.maxVertex = 3 * triangleCount_ - 1;
  t.indexType = VK_INDEX_TYPE_NONE_KHR;
  return g;
}

VkAccelerationStructureGeometryKHR SceneAccel::tlasGeometry() const {
  VkAccelerationStructureGeometryKHR g{VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_GEOMETRY_KHR};
  g.geometryType = VK_GEOMETRY_TYPE_INSTANCES_KHR;
  g.flags = VK_GEOMETRY_OPAQUE_BIT_KHR;
  g.geometry.instances.sType = VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_GEOMETRY_INSTANCES_DATA_KHR;
  g.geometry.instances.arrayOfPointers = VK_FALSE;
  g.geometry.instances.data.deviceAddress = vk_.address(instances_);
  return g;
}

VkDeviceAddress SceneAccel::scratchAddress() const { return alignUp(vk_.address(scratch_), vk_.scratchAlignment); }

void SceneAccel::recordBuild(VkCommandBuffer cmd) {
  auto barrier = [&](VkPipelineStageFlags src, VkAccessFlags srcAccess, VkPipelineStageFlags dst, VkAccessFlags dstAccess) {
    VkMemoryBarrier b{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    b.srcAccessMask = srcAccess;
    b.dstAccessMask = dstAccess;
    vkCmdPipelineBarrier(cmd, src, dst, 0, 1, &b, 0, nullptr, 0, nullptr);
  };
  const VkPipelineStageFlags kBuild = VK_PIPELINE_STAGE_ACCELERATION_STRUCTURE_BUILD_BIT_KHR;
  const VkAccessFlags kAccelRW = VK_ACCESS_ACCELERATION_STRUCTURE_READ_BIT_KHR | VK_ACCESS_ACCELERATION_STRUCTURE_WRITE_BIT_KHR;
  // The triangles were just copied in, and the previous frame's shaders may still read the
  // structures being rebuilt.
  barrier(VK_PIPELINE_STAGE_TRANSFER_BIT | VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
          VK_ACCESS_TRANSFER_WRITE_BIT | VK_ACCESS_SHADER_READ_BIT, kBuild, VK_ACCESS_SHADER_READ_BIT | kAccelRW);
  auto buildOne = [&](VkAccelerationStructureTypeKHR type, const VkAccelerationStructureGeometryKHR& geometry,
                      VkAccelerationStructureKHR dst, uint32_t primitives) {
    VkAccelerationStructureBuildGeometryInfoKHR info{VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_BUILD_GEOMETRY_INFO_KHR};
    info.type = type;
    info.flags = VK_BUILD_ACCELERATION_STRUCTURE_PREFER_FAST_TRACE_BIT_KHR;
    info.mode = VK_BUILD_ACCELERATION_STRUCTURE_MODE_BUILD_KHR;
    info.dstAccelerationStructure = dst;
    info.geometryCount = 1;
    info.pGeometries = &geometry;
    info.scratchData.deviceAddress = scratchAddress();
    VkAccelerationStructureBuildRangeInfoKHR range{primitives, 0, 0, 0};
    const VkAccelerationStructureBuildRangeInfoKHR* ranges = &range;
    build_(cmd, 1, &info, &ranges);
  };
  if (blas_) {
    VkAccelerationStructureGeometryKHR g = blasGeometry();
    buildOne(VK_ACCELERATION_STRUCTURE_TYPE_BOTTOM_LEVEL_KHR, g, blas_, triangleCount_);
    // The top level reads the bottom one, and reuses its scratch memory.
    barrier(kBuild, kAccelRW, kBuild, kAccelRW);
  }
  VkAccelerationStructureGeometryKHR g = tlasGeometry();
  buildOne(VK_ACCELERATION_STRUCTURE_TYPE_TOP_LEVEL_KHR, g, tlas_, blas_ ? 1 : 0);
  barrier(kBuild, VK_ACCESS_ACCELERATION_STRUCTURE_WRITE_BIT_KHR, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
          VK_ACCESS_ACCELERATION_STRUCTURE_READ_BIT_KHR);
}

}  // namespace vr
