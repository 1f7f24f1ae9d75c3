// The host-built BVH the compute shaders traverse (shaders/bvh.glsl): binned SAH over all
// world-space triangles of a frame, flattened depth-first into a node array whose inner nodes
// have adjacent children. Portable to every Vulkan device (no ray-tracing extension needed).
#pragma once
#include <cstddef>
#include <cstdint>
#include <vector>

#include "gpu_params.h"
#include "scene_io.h"

namespace vr {

// The layouts of shaders/gpu_params.h (BVH_NODE_VEC4S, TRIANGLE_VEC4S) in floats.
inline constexpr size_t kNodeFloats = 4 * BVH_NODE_VEC4S;
inline constexpr size_t kTriangleFloats = 4 * TRIANGLE_VEC4S;

struct FlatBvh {
  std::vector<float> nodes;       // kNodeFloats a node: min.xyz, first (int bits), max.xyz, count (int bits)
  std::vector<float> triangles;   // kTriangleFloats a triangle: v0.xyz, mesh (bits), v1.xyz, prim (bits), v2.xyz, 0
  int nodeCount = 0, triangleCount = 0, depth = 0;
};

// World positions of every mesh at `frame` (Mat4::point, as tracer.cpp computes them).
std::vector<std::vector<Vec3>> worldPositions(const SceneData& scene, int frame);
FlatBvh buildBvh(const SceneData& scene, const std::vector<std::vector<Vec3>>& world);
// The triangle array alone, in mesh order, no nodes: the ray-query traversal, for which the
// driver builds its own acceleration structure over it (src/accel.h).
FlatBvh triangleArray(const SceneData& scene, const std::vector<std::vector<Vec3>>& world);
// The host BVH of an animated scene whose motion is a few meshes beside many static ones: the
// static meshes' subtree is built once, the moving meshes' subtree is rebuilt each frame, and
// the two hang under one root (node 0: children 1, the static root, and 2, the moving root;
// the static nodes follow from 3, the moving ones after them; the static triangles first).
// A frame then pays for the moving triangles only, and uploads only what changed.
class SplitBvh {
 public:
  explicit SplitBvh(const SceneData& scene);
  bool useful() const { return useful_; }   // both parts have triangles (else buildBvh)
  // Frame `frame` in full: the first frame's upload.
  const FlatBvh& build(int frame);
  // A later frame: the moving part rebuilt; the float ranges of nodes and triangles that changed.
  const FlatBvh& update(int frame, std::vector<std::pair<size_t, size_t>>& nodeFloats,
                        std::pair<size_t, size_t>& triangleFloats);

 private:
  const SceneData& scene_;
  bool useful_ = false;
  FlatBvh flat_;
  size_t staticNodes_ = 0, staticTriangles_ = 0;
  float staticBox_[6] = {};
  void buildMoving(int frame);
};

// triangleArray's slots of one mesh: its first triangle, in mesh order.
std::vector<uint32_t> firstTriangles(const SceneData& scene);
// The world-space triangles of one mesh at `frame`, in triangleArray's layout (kTriangleFloats a
// triangle), from its first slot on: a moving mesh's part of the array, rewritten alone.
void writeMeshTriangles(const SceneData& scene, int mesh, int frame, float* out);

}  // namespace vr
