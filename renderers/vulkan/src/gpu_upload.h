// A frame's inputs to the device: the host writes them into the staging buffers (the BVH or the
// moving meshes' triangles when geometry moved, the mesh records, the emitter records and their
// alias table) and the frame constants into their uniform buffer; recordUpload() copies what is
// staged into the device buffers before the passes read it.
#pragma once
#include <utility>
#include <vector>

#include "bvh.h"
#include "emitters.h"
#include "gpu_resources.h"

namespace vr {

// The world-space geometry of the frame (BVH nodes and triangles, or the triangle array and the
// acceleration structures of the ray-query traversal) and the mesh records.
class GeometryUpload {
 public:
  GeometryUpload(const SceneData& scene, GpuResources& resources, const SequenceShape& shape);
  // Stages scene frame sf's geometry where it changed since the frame last staged (a static
  // scene: the first frame only); the next recordUpload copies it.
  void stageGeometry(int sf);
  // The mesh records (gpu_params.h MESH_VEC4S): this frame's world -> local (reprojection), the
  // previous frame's local -> world, albedo, emission.
  void stageMeshes(int sf, int sfPrev);
  // After the previous submission's writes: what is staged to the device buffers and the ray
  // counters zeroed, before this submission's passes read them. The geometry is copied once a
  // frame (the device buffers keep it for the frame's later submissions).
  void recordUpload(VkCommandBuffer cmd, size_t emitterCount, size_t prevEmitterCount);
  // Ray query: the driver's structures over the triangles just uploaded, before any ray.
  void recordAccelBuild(VkCommandBuffer cmd);

 private:
  const SceneData& scene_;
  GpuResources& R_;
  const SequenceShape& shape_;
  SplitBvh split_;
  std::vector<uint32_t> firstTriangle_;
  int builtFrame_ = -1;
  std::vector<VkBufferCopy> nodeRegions_, trisRegions_;   // what of the node / triangle arrays changed
  bool geometryStaged_ = false, accelPending_ = false;

  void stage(Binding binding, std::vector<VkBufferCopy>& regions, const float* src, size_t first, size_t count);
  void stageMovingTriangles(int sf);
  void stageMovingSubtree(int sf);
  void stageWholeGeometry(int sf);
};

// The frame's constants but for its emitters (emitterCount, prevEmitterCount, totalPower: set
// once the emitter set is known). prevCameraToCamera: the previous frame's, null on the first.
gpu::FrameConstants frameConstants(const SceneData& scene, const SequenceShape& shape, uint32_t seed, int frame,
                                   int sf, const Mat4* prevCameraToCamera);
void writeFrameConstants(GpuResources& R, const gpu::FrameConstants& fc);
// The emitter records of the frame and their alias table into the staging buffers.
void stageEmitters(GpuResources& R, const EmitterSet& set, const std::vector<float>& records);

}  // namespace vr
