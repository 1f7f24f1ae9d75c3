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

Prim makePrim(Vec3 v0, Vec3 v1, Vec3 v2, int mesh, int prim) {
  Prim p;
  p.v0 = v0; p.v1 = v1; p.v2 = v2;
  p.box.grow(v0); p.box.grow(v1); p.box.grow(v2);
  p.centroid = (p.box.lo + p.box.hi) * 0.5f;
  p.mesh = mesh;
  p.prim = prim;
  return p;
}

// The kTriangleFloats of a triangle in the array the shaders read (trace.glsl).
void packTriangle(float* out, Vec3 v0, Vec3 v1, Vec3 v2, int mesh, int prim) {
  float v[kTriangleFloats] = {v0.x, v0.y, v0.z, bits(mesh), v1.x, v1.y, v1.z, bits(prim), v2.x, v2.y, v2.z, 0};
  std::memcpy(out, v, sizeof v);
}

}  // namespace

std::vector<std::vector<Vec3>> worldPositions(const SceneData& scene, int frame) {
  std::vector<std::vector<Vec3>> world(scene.meshes.size());
  for (size_t i = 0; i < scene.meshes.size(); ++i) {
    const MeshData& m = scene.meshes[i];
    const Mat4& xf = m.toWorld[frame];
    const std::vector<Vec3>& local = m.framePositions(frame);   // a deforming mesh's points of the frame
    world[i].resize(local.size());
    for (size_t v = 0; v < local.size(); ++v) world[i][v] = xf.point(local[v]);
  }
  return world;
}

namespace {

std::vector<Prim> collectPrims(const SceneData& scene, const std::vector<std::vector<Vec3>>& world) {
  std::vector<Prim> prims;
  for (size_t m = 0; m < scene.meshes.size(); ++m) {
    const auto& idx = scene.meshes[m].indices;
    for (size_t t = 0; t + 2 < idx.size(); t += 3)
      prims.push_back(makePrim(world[m][idx[t]], world[m][idx[t + 1]], world[m][idx[t + 2]], int(m), int(t / 3)));
  }
  return prims;
}

void packTriangles(const std::vector<Prim>& prims, FlatBvh& out) {
  out.triangleCount = int(prims.size());
  out.triangles.resize(kTriangleFloats * prims.size());
  for (size_t i = 0; i < prims.size(); ++i)
    packTriangle(&out.triangles[kTriangleFloats * i], prims[i].v0, prims[i].v1, prims[i].v2, prims[i].mesh, prims[i].prim);
}

// The triangles of the static (movingOnes false) or the moving meshes at `frame`.
std::vector<Prim> collectPrimsOf(const SceneData& scene, int frame, bool movingOnes) {
  std::vector<Prim> prims;
  for (size_t m = 0; m < scene.meshes.size(); ++m) {
    const MeshData& md = scene.meshes[m];
    if (md.animated() != movingOnes) continue;
    const Mat4& xf = md.toWorld[frame];
    const std::vector<Vec3>& p = md.framePositions(frame);
    for (size_t t = 0; t + 2 < md.indices.size(); t += 3)
      prims.push_back(makePrim(xf.point(p[md.indices[t]]), xf.point(p[md.indices[t + 1]]),
                               xf.point(p[md.indices[t + 2]]), int(m), int(t / 3)));
  }
  return prims;
}

// One part's tree in the split layout: node k of the part at index(k), leaves' triangles from
// triangleOffset on. Writes the part's nodes and triangles at their places in out.
void flattenPart(std::vector<Prim>& prims, size_t rootIndex, size_t base, size_t triangleOffset, FlatBvh& out,
                 size_t& nodeCount, float box[6]) {
  Builder b{prims, {}, 0};
  b.nodes.reserve(2 * prims.size());
  b.nodes.emplace_back();
  b.build(0, 0, int(prims.size()), 0);
  nodeCount = b.nodes.size();
  out.depth = std::max(out.depth, b.maxDepth + 1);
  auto index = [&](size_t k) { return k == 0 ? rootIndex : base + k; };
  size_t need = kNodeFloats * (base + nodeCount);
  if (out.nodes.size() < need) out.nodes.resize(need);
  for (size_t k = 0; k < b.nodes.size(); ++k) {
    const Node& n = b.nodes[k];
    int first = n.count > 0 ? int(triangleOffset) + n.first : int(index(size_t(n.first)));
    float v[kNodeFloats] = {n.box.lo.x, n.box.lo.y, n.box.lo.z, bits(first), n.box.hi.x, n.box.hi.y, n.box.hi.z, bits(n.count)};
    std::memcpy(&out.nodes[kNodeFloats * index(k)], v, sizeof v);
  }
  const Box& root = b.nodes[0].box;
  float r[6] = {root.lo.x, root.lo.y, root.lo.z, root.hi.x, root.hi.y, root.hi.z};
  std::memcpy(box, r, sizeof r);
  size_t needTris = kTriangleFloats * (triangleOffset + prims.size());
  if (out.triangles.size() < needTris) out.triangles.resize(needTris);
  for (size_t i = 0; i < prims.size(); ++i)
    packTriangle(&out.triangles[kTriangleFloats * (triangleOffset + i)], prims[i].v0, prims[i].v1, prims[i].v2, prims[i].mesh,
                 prims[i].prim);
}

void writeRoot(FlatBvh& out, const float a[6], const float b[6]) {
  float v[kNodeFloats] = {std::min(a[0], b[0]), std::min(a[1], b[1]), std::min(a[2], b[2]), bits(1),
                std::max(a[3], b[3]), std::max(a[4], b[4]), std::max(a[5], b[5]), bits(0)};
  std::memcpy(&out.nodes[0], v, sizeof v);
}

}  // namespace

SplitBvh::SplitBvh(const SceneData& scene) : scene_(scene) {
  size_t moving = 0, still = 0;
  for (const MeshData& m : scene.meshes) (m.animated() ? moving : still) += m.indices.size() / 3;
  useful_ = moving > 0 && still > 0;
}

const FlatBvh& SplitBvh::build(int frame) {
  flat_ = FlatBvh();
  std::vector<Prim> still = collectPrimsOf(scene_, frame, false);
  staticTriangles_ = still.size();
  flat_.nodes.assign(kNodeFloats * 3, 0.0f);
  flattenPart(still, 1, 2, 0, flat_, staticNodes_, staticBox_);
  buildMoving(frame);
  return flat_;
}

void SplitBvh::buildMoving(int frame) {
  std::vector<Prim> moving = collectPrimsOf(scene_, frame, true);
  size_t movingNodes = 0;
  float box[6];
  // Moving nodes after the static ones: node k >= 1 at staticNodes_ + 1 + k.
  flat_.nodes.resize(kNodeFloats * (staticNodes_ + 2));
  flattenPart(moving, 2, staticNodes_ + 1, staticTriangles_, flat_, movingNodes, box);
  flat_.nodes.resize(kNodeFloats * (staticNodes_ + 1 + movingNodes));
  writeRoot(flat_, staticBox_, box);
  flat_.nodeCount = int(staticNodes_ + 1 + movingNodes);
  flat_.triangleCount = int(staticTriangles_ + moving.size());
}

const FlatBvh& SplitBvh::update(int frame, std::vector<std::pair<size_t, size_t>>& nodeFloats,
                                std::pair<size_t, size_t>& triangleFloats) {
  buildMoving(frame);
  nodeFloats = {{0, kNodeFloats * 3},
                {kNodeFloats * (staticNodes_ + 2), flat_.nodes.size() - kNodeFloats * (staticNodes_ + 2)}};
  triangleFloats = {kTriangleFloats * staticTriangles_, flat_.triangles.size() - kTriangleFloats * staticTriangles_};
  return flat_;
}

std::vector<uint32_t> firstTriangles(const SceneData& scene) {
  std::vector<uint32_t> first;
  uint32_t n = 0;
  for (const MeshData& m : scene.meshes) {
    first.push_back(n);
    n += uint32_t(m.indices.size() / 3);
  }
  return first;
}

void writeMeshTriangles(const SceneData& scene, int mesh, int frame, float* out) {
  const MeshData& m = scene.meshes[mesh];
  const Mat4& xf = m.toWorld[frame];
  const std::vector<Vec3>& p = m.framePositions(frame);
  for (size_t t = 0; t + 2 < m.indices.size(); t += 3)
    packTriangle(out + kTriangleFloats * (t / 3), xf.point(p[m.indices[t]]), xf.point(p[m.indices[t + 1]]), xf.point(p[m.indices[t + 2]]),
                 mesh, int(t / 3));
}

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
  out.nodes.reserve(kNodeFloats * b.nodes.size());
  for (const Node& n : b.nodes) {
    float v[kNodeFloats] = {n.box.lo.x, n.box.lo.y, n.box.lo.z, bits(n.first), n.box.hi.x, n.box.hi.y, n.box.hi.z, bits(n.count)};
    out.nodes.insert(out.nodes.end(), v, v + kNodeFloats);
  }
  packTriangles(prims, out);   // in the tree's leaf order
  return out;
}

}  // namespace vr
