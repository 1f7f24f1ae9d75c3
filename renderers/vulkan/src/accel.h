// The acceleration structures of the ray-query traversal (shaders/ray_query.glsl): one bottom
// level per mesh over its local-space triangles, built once, and one top level with an instance
// per mesh carrying the frame's transform. A rigidly moving mesh only rebuilds the top level; a
// deforming one (per-frame points, interchange "deforming_meshes") also its own bottom level. Each instance's custom index is
// the mesh's first triangle in the frame's world-space triangle array (src/bvh.h
// triangleArray: mesh order), so custom index + primitive index is the array index the shaders
// share with the bvh-compute traversal.
// Copies of one PointInstancer prototype (MeshData::prototype, src/main.cpp expands instance
// tables) share one bottom level: a bottom level per prototype, a top-level instance per copy.
#pragma once
#include <vector>

#include "scene_io.h"
#include "vk_context.h"

namespace vr {

class SceneAccel {
 public:
  SceneAccel(VulkanContext& vk, const SceneData& scene);
  ~SceneAccel();
  SceneAccel(const SceneAccel&) = delete;
  SceneAccel& operator=(const SceneAccel&) = delete;

  // The instance transforms of scene frame `frame` (host memory: call between submissions).
  void setFrame(const SceneData& scene, int frame);
  // Records the builds: the bottom levels the first time, then the top level; leaves the top
  // level readable by compute shaders.
  void recordBuild(VkCommandBuffer cmd);
  VkAccelerationStructureKHR topLevel() const { return tlas_; }

 private:
  struct Bottom {
    int mesh = 0;                     // the first mesh of this geometry
    uint32_t localFirst = 0, triangles = 0;   // its triangles in localTriangles_
    Buffer storage;
    VkAccelerationStructureKHR handle = VK_NULL_HANDLE;
    VkDeviceSize scratchOffset = 0;
    bool deforming = false;   // rebuilt every frame from the frame's points
  };
  VulkanContext& vk_;
  struct Top {                        // a top-level instance: one per mesh with triangles
    int mesh = 0;
    uint32_t firstTriangle = 0;       // the custom index: the mesh's first world-array triangle
    size_t bottom = 0;
  };
  std::vector<Bottom> bottoms_;
  std::vector<Top> tops_;
  Buffer localTriangles_, instances_, tlasStorage_, scratch_;
  VkAccelerationStructureKHR tlas_ = VK_NULL_HANDLE;
  bool bottomsBuilt_ = false;
  PFN_vkCreateAccelerationStructureKHR create_ = nullptr;
  PFN_vkDestroyAccelerationStructureKHR destroy_ = nullptr;
  PFN_vkGetAccelerationStructureBuildSizesKHR sizes_ = nullptr;
  PFN_vkCmdBuildAccelerationStructuresKHR build_ = nullptr;
  PFN_vkGetAccelerationStructureDeviceAddressKHR address_ = nullptr;

  void writeLocalTriangles(const SceneData& scene, const Bottom& b, int frame);
  VkAccelerationStructureGeometryKHR bottomGeometry(const Bottom& b) const;
  VkAccelerationStructureGeometryKHR topGeometry() const;
  VkDeviceAddress scratchAddress(VkDeviceSize offset) const;
};

}  // namespace vr
