#include "bvh.h"

#include <algorithm>
#include <cstring>
#include <limits>

namespace vr {
namespace {

struct Box {
  Vec3 lo{std::numeric_limits<float>::max(), std::numeric_limits<float>::max(), std::numeric_limits<float>::max()};
  Vec3 hi{-std::numeric_limits<float>::max(), -std::numeric_limits<float>::max(), -std::numeric_limits<float>::max()};
  void grow(Vec3 p) {
    lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
    hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
  }
  void grow(const Box& b) { grow(b.lo); grow(b.hi); }
  float area() const {
    if (lo.x > hi.x) return 0;
    Vec3 d = hi - lo;
    return 2 * (d.x * d.y + d.y * d.z + d.z * d.x);
  }
};

struct Prim { Box box; Vec3 centroid; int mesh, prim; Vec3 v0, v1, v2; };
struct Node { Box box; int first = 0, count = 0; };   // count 0: inner, children first, first + 1

constexpr int kBins = 16, kLeafSize = 4;

struct Builder {
  std::vector<Prim>& prims;
  std::vector<Node> nodes;
  int maxDepth = 0;

  void build(int nodeIndex, int begin, int end, int depth) {
    maxDepth = std::max(maxDepth, depth);
    Box box, cbox;
    for (int i = begin; i < end; ++i) { box.grow(prims[i].box); cbox.grow(prims[i].centroid); }
    nodes[nodeIndex].box = box;
    int n = end - begin;
    auto leaf = [&]() { nodes[nodeIndex].first = begin; nodes[nodeIndex].count = n; };
    if (n <= kLeafSize || depth >= 60) return leaf();
    // Binned SAH over the three axes of the centroid bounds.
    float bestCost = std::numeric_limits<float>::max();
    int bestAxis = -1, bestSplit = 0;
    for (int axis = 0; axis < 3; ++axis) {
      float lo = cbox.lo[axis], hi = cbox.hi[axis];
      if (!(hi > lo)) continue;
      Box bins[kBins];
      int counts[kBins] = {0};
      float scale = kBins / (hi - lo);
      for (int i = begin; i < end; ++i) {
        int b = std::min(kBins - 1, int((prims[i].centroid[axis] - lo) * scale));
        bins[b].grow(prims[i].box);
        ++counts[b];
      }
      float rightArea[kBins];
      int rightCount[kBins];
      Box acc;
      int cnt = 0;
      for (int b = kBins - 1; b > 0; --b) {
        acc.grow(bins[b]);
        cnt += counts[b];
        rightArea[b] = acc.area();
        rightCount[b] = cnt;
      }
      acc = Box();
      cnt = 0;
      for (int b = 0; b < kBins - 1; ++b) {
        acc.grow(bins[b]);
        cnt += counts[b];
        if (cnt == 0 || rightCount[b + 1] == 0) continue;
        float cost = acc.area() * cnt + rightArea[b + 1] * rightCount[b + 1];
        if (cost < bestCost) { bestCost = cost; bestAxis = axis; bestSplit = b + 1; }
      }
    }
    float leafCost = box.area() * n;
    int mid;
    if (bestAxis < 0 || (bestCost >= leafCost && n <= 16)) {
      if (bestAxis < 0 && n > 16) {
        mid = begin + n / 2;   // coincident centroids: split in the middle
      } else {
        return leaf();
      }
    } else {
      float lo = cbox.lo[bestAxis], scale = kBins / (cbox.hi[bestAxis] - lo);
      auto it = std::partition(prims.begin() + begin, prims.begin() + end, [&](const Prim& p) {
        return std::min(kBins - 1, int((p.centroid[bestAxis] - lo) * scale)) < bestSplit;
      });
      mid = int(it - prims.begin());
      if (mid == begin || mid == end) mid = begin + n / 2;
    }
    int left = int(nodes.size());
    nodes.emplace_back();
    nodes.emplace_back();
    nodes[nodeIndex].first = left;
    nodes[nodeIndex].count = 0;
    build(left, begin, mid, depth + 1);
    build(left + 1, mid, end, depth + 1);
  }
};

float bits(int v) { float f; std::memcpy(&f, &v, 4); return f; }

}  // namespace

std::vector<std::vector<Vec3>> worldPositions(const SceneData& scene, int frame) {
  std::vector<std::vector<Vec3>> world(scene.meshes.size());
  for (size_t i = 0; i < scene.meshes.size(); ++i) {
    const MeshData& m = scene.meshes[i];
    const Mat4& xf = m.toWorld[frame];
    world[i].resize(m.positions.size());
    for (size_t v = 0; v < m.positions.size(); ++v) world[i][v] = xf.point(m.positions[v]);
  }
  return world;
}

namespace {

std::vector<Prim> collectPrims(const SceneData& scene, const std::vector<std::vector<Vec3>>& world) {
  std::vector<Prim> prims;
  for (size_t m = 0; m < scene.meshes.size(); ++m) {
    const auto& idx = scene.meshes[m].indices;
    for (size_t t = 0; t + 2 < idx.size(); t += 3) {
      Prim p;
      p.v0 = world[m][idx[t]]; p.v1 = world[m][idx[t + 1]]; p.v2 = world[m][idx[t + 2]];
      p.box.grow(p.v0); p.box.grow(p.v1); p.box.grow(p.v2);
      p.centroid = (p.box.lo + p.box.hi) * 0.5f;
      p.mesh = int(m);
      p.prim = int(t / 3);
      prims.push_back(p);
    }
  }
  return prims;
}

void packTriangles(const std::vector<Prim>& prims, FlatBvh& out) {
  out.triangleCount = int(prims.size());
  out.triangles.reserve(12 * prims.size());
  for (const Prim& p : prims) {
    float v[12] = {p.v0.x, p.v0.y, p.v0.z, bits(p.mesh), p.v1.x, p.v1.y, p.v1.z, bits(p.prim), p.v2.x, p.v2.y, p.v2.z, 0};
    out.triangles.insert(out.triangles.end(), v, v + 12);
  }
}

}  // namespace

FlatBvh triangleArray(const SceneData& scene, const std::vector<std::vector<Vec3>>& world) {
  FlatBvh out;
  packTriangles(collectPrims(scene, world), out);
  return out;
}

FlatBvh buildBvh(const SceneData& scene, const std::vector<std::vector<Vec3>>& world) {
  std::vector<Prim> prims = collectPrims(scene, world);
  FlatBvh out;
  if (prims.empty()) return out;
  Builder b{prims, {}, 0};
  b.nodes.reserve(2 * prims.size());
  b.nodes.emplace_back();
  b.build(0, 0, int(prims.size()), 0);
  out.nodeCount = int(b.nodes.size());
  out.depth = b.maxDepth;
  out.nodes.reserve(8 * b.nodes.size());
  for (const Node& n : b.nodes) {
    float v[8] = {n.box.lo.x, n.box.lo.y, n.box.lo.z, bits(n.first), n.box.hi.x, n.box.hi.y, n.box.hi.z, bits(n.count)};
    out.nodes.insert(out.nodes.end(), v, v + 8);
  }
  packTriangles(prims, out);   // in the tree's leaf order
  return out;
}

}  // namespace vr
