// The host-built BVH the compute shaders traverse (shaders/bvh.glsl): binned SAH over all
// world-space triangles of a frame, flattened depth-first into a node array whose inner nodes
// have adjacent children. Portable to every Vulkan device (no ray-tracing extension needed).
#pragma once
#include <cstdint>
#include <vector>

#include "scene_io.h"

namespace vr {

struct FlatBvh {
  std::vector<float> nodes;       // 8 floats a node: min.xyz, first (int bits), max.xyz, count (int bits)
  std::vector<float> triangles;   // 12 floats a triangle: v0.xyz, mesh (bits), v1.xyz, prim (bits), v2.xyz, 0
  int nodeCount = 0, triangleCount = 0, depth = 0;
};

// World positions of every mesh at `frame` (Mat4::point, as tracer.cpp computes them).
std::vector<std::vector<Vec3>> worldPositions(const SceneData& scene, int frame);
FlatBvh buildBvh(const SceneData& scene, const std::vector<std::vector<Vec3>>& world);
// The triangle array alone, in mesh order, no nodes: the ray-query traversal, for which the
// driver builds its own acceleration structure over it (src/accel.h).
FlatBvh triangleArray(const SceneData& scene, const std::vector<std::vector<Vec3>>& world);

}  // namespace vr
