// The acceleration structures of the ray-query traversal (shaders/ray_query.glsl): one
// bottom-level structure over the frame's world-space triangle array as uploaded for the
// shaders (non-indexed, 16-byte vertex stride: the primitive index is the array index), and one
// top-level structure holding it once with the identity transform. Sized once for the scene's
// triangle count; rebuilt on the device whenever the host uploads new triangles (a mesh moved).
#pragma once
#include "vk_context.h"

namespace vr {

class SceneAccel {
 public:
  // triangles: the device buffer of 12 floats a triangle (with SHADER_DEVICE_ADDRESS and
  // ACCELERATION_STRUCTURE_BUILD_INPUT_READ_ONLY usage).
  SceneAccel(VulkanContext& vk, const Buffer& triangles, uint32_t triangleCount);
  ~SceneAccel();
  SceneAccel(const SceneAccel&) = delete;
  SceneAccel& operator=(const SceneAccel&) = delete;

  // Records the builds (bottom, then top) after the triangles' upload; leaves the top level
  // readable by compute shaders.
  void recordBuild(VkCommandBuffer cmd);
  VkAccelerationStructureKHR topLevel() const { return tlas_; }

 private:
  VulkanContext& vk_;
  const Buffer& triangles_;
  uint32_t triangleCount_;
  Buffer blasBuffer_, tlasBuffer_, scratch_, instances_;
  VkAccelerationStructureKHR blas_ = VK_NULL_HANDLE, tlas_ = VK_NULL_HANDLE;
  VkDeviceSize blasScratch_ = 0, tlasScratch_ = 0;
  PFN_vkCreateAccelerationStructureKHR create_ = nullptr;
  PFN_vkDestroyAccelerationStructureKHR destroy_ = nullptr;
  PFN_vkGetAccelerationStructureBuildSizesKHR sizes_ = nullptr;
  PFN_vkCmdBuildAccelerationStructuresKHR build_ = nullptr;
  PFN_vkGetAccelerationStructureDeviceAddressKHR address_ = nullptr;

  VkAccelerationStructureGeometryKHR blasGeometry() const;
  VkAccelerationStructureGeometryKHR tlasGeometry() const;
  VkDeviceAddress scratchAddress() const;
};

}  // namespace vr
