#include "gpu_upload.h"

#include <algorithm>
#include <cstring>

#include "gpu_submit.h"

namespace vr {
namespace {

void matrixToFloat(const Mat4& m, gpu::mat4& out) {   // column-major for GLSL
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) out.m[4 * c + r] = float(m.m[r][c]);
}

// A mesh record as the shaders read it (meshData[MESH_VEC4S * mesh + k]).
struct MeshRecord {
  gpu::mat4 worldToLocal;       // this frame
  gpu::mat4 prevLocalToWorld;   // the previous frame
  float albedoLeftHanded[4];    // albedo.rgb, 1 for a left-handed winding
  float emission[4];            // emission.rgb, 0
};
static_assert(sizeof(MeshRecord) == MESH_VEC4S * kVec4Bytes, "MeshRecord = gpu_params.h MESH_VEC4S");

}  // namespace

GeometryUpload::GeometryUpload(const SceneData& scene, GpuResources& resources, const SequenceShape& shape)
    : scene_(scene), R_(resources), shape_(shape), split_(scene), firstTriangle_(firstTriangles(scene)) {}

// A float range [first, first + count) of an array: into its staging buffer, and onto the copies
// the upload records. src null: the range was written into staging in place.
void GeometryUpload::stage(Binding binding, std::vector<VkBufferCopy>& regions, const float* src, size_t first,
                           size_t count) {
  if (count == 0) return;
  if (src) std::memcpy(static_cast<float*>(R_.staging[binding].mapped) + first, src + first, count * sizeof(float));
  regions.push_back({first * sizeof(float), first * sizeof(float), count * sizeof(float)});
}

void GeometryUpload::stageGeometry(int sf) {
  if (builtFrame_ >= 0 && !(shape_.animated && builtFrame_ != sf)) return;
  trisRegions_.clear();
  nodeRegions_.clear();
  if (shape_.rayQuery && builtFrame_ >= 0) stageMovingTriangles(sf);
  else if (!shape_.rayQuery && split_.useful() && builtFrame_ >= 0) stageMovingSubtree(sf);
  else stageWholeGeometry(sf);
  builtFrame_ = sf;
  geometryStaged_ = true;
}

// Ray query: the static meshes' triangles stand; the moving ones' are rewritten and uploaded.
void GeometryUpload::stageMovingTriangles(int sf) {
  float* staged = static_cast<float*>(R_.staging[bTris].mapped);
  for (size_t m = 0; m < shape_.meshCount; ++m)
    if (scene_.meshes[m].animated() && !scene_.meshes[m].indices.empty()) {
      const size_t first = kTriangleFloats * size_t(firstTriangle_[m]);
      writeMeshTriangles(scene_, int(m), sf, staged + first);
      stage(bTris, trisRegions_, nullptr, first, kTriangleFloats * (scene_.meshes[m].indices.size() / 3));
    }
}

// bvh-compute: the static subtree stands; the moving one is rebuilt, and only it is uploaded.
void GeometryUpload::stageMovingSubtree(int sf) {
  std::vector<std::pair<size_t, size_t>> nodeFloats;
  std::pair<size_t, size_t> triFloats;
  const FlatBvh& b = split_.update(sf, nodeFloats, triFloats);
  // (a moving subtree that is one leaf has no nodes past its root: an empty range)
  for (auto [first, count] : nodeFloats) stage(bNodes, nodeRegions_, b.nodes.data(), first, count);
  stage(bTris, trisRegions_, b.triangles.data(), triFloats.first, triFloats.second);
}

// The first frame. Ray query: the triangle array, over which the driver builds its structure
// (recordAccelBuild). bvh-compute: the whole tree (split in a static and a moving part where
// that helps).
void GeometryUpload::stageWholeGeometry(int sf) {
  FlatBvh built;   // split_.build's tree stays in the SplitBvh: no copy of it
  const FlatBvh& b = shape_.rayQuery ? (built = triangleArray(scene_, worldPositions(scene_, sf)))
                     : split_.useful() ? split_.build(sf)
                                       : (built = buildBvh(scene_, worldPositions(scene_, sf)));
  stage(bNodes, nodeRegions_, b.nodes.data(), 0, b.nodes.size());
  stage(bTris, trisRegions_, b.triangles.data(), 0, b.triangles.size());
}

void GeometryUpload::stageMeshes(int sf, int sfPrev) {
  MeshRecord* records = static_cast<MeshRecord*>(R_.staging[bMeshes].mapped);
  for (size_t m = 0; m < shape_.meshCount; ++m) {
    const MeshData& md = scene_.meshes[m];
    MeshRecord r;
    matrixToFloat(inverseAffine(md.toWorld[sf]), r.worldToLocal);
    matrixToFloat(md.toWorld[sfPrev], r.prevLocalToWorld);
    const float albedo[4] = {md.albedo.x, md.albedo.y, md.albedo.z, md.leftHanded ? 1.0f : 0.0f};
    float links;   // the light-link mask as its bits (shaders/emitters.glsl emitterLights)
    std::memcpy(&links, &md.lightLinks, sizeof links);
    const float emission[4] = {md.emission.x, md.emission.y, md.emission.z, links};
    std::memcpy(r.albedoLeftHanded, albedo, sizeof albedo);
    std::memcpy(r.emission, emission, sizeof emission);
    std::memcpy(&records[m], &r, sizeof r);
  }
}

void GeometryUpload::recordUpload(VkCommandBuffer cmd, size_t emitterCount, size_t prevEmitterCount) {
  memoryBarrier(cmd, kComputeStage | kTransferStage, VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT,
                kComputeStage | kTransferStage,
                kShaderReadWrite | VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT);
  if (geometryStaged_) {
    if (!nodeRegions_.empty())
      vkCmdCopyBuffer(cmd, R_.staging[bNodes].buffer, R_.buffers[bNodes].buffer, uint32_t(nodeRegions_.size()),
                      nodeRegions_.data());
    if (!trisRegions_.empty())
      vkCmdCopyBuffer(cmd, R_.staging[bTris].buffer, R_.buffers[bTris].buffer, uint32_t(trisRegions_.size()),
                      trisRegions_.data());
    geometryStaged_ = false;
    if (shape_.rayQuery) R_.accel->setFrame(scene_, builtFrame_);   // the instances move; the bottom levels stay
    accelPending_ = shape_.rayQuery;
  }
  copyBuffer(cmd, R_.staging[bMeshes], R_.buffers[bMeshes], shape_.meshCount * MESH_VEC4S * kVec4Bytes);
  copyBuffer(cmd, R_.staging[bEmitters], R_.buffers[bEmitters], emitterCount * EMITTER_VEC4S * kVec4Bytes);
  copyBuffer(cmd, R_.staging[bAlias], R_.buffers[bAlias], emitterCount * ALIAS_FLOATS * sizeof(float));
  if (prevEmitterCount)
    copyBuffer(cmd, R_.staging[bPrevEmitters], R_.buffers[bPrevEmitters], prevEmitterCount * EMITTER_VEC4S * kVec4Bytes);
  vkCmdFillBuffer(cmd, R_.buffers[bCounters].buffer, 0, VK_WHOLE_SIZE, 0);
  memoryBarrier(cmd, kTransferStage, VK_ACCESS_TRANSFER_WRITE_BIT, kComputeStage, kShaderReadWrite);
}

void GeometryUpload::recordAccelBuild(VkCommandBuffer cmd) {
  if (accelPending_) R_.accel->recordBuild(cmd);
  accelPending_ = false;
}

gpu::FrameConstants frameConstants(const SceneData& scene, const SequenceShape& shape, uint32_t seed, int frame,
                                   int sf, const Mat4* prevCameraToCamera) {
  const Mat4 camToWorld = scene.camera.toWorld[sf];
  const Mat4 camToCamera = inverseAffine(camToWorld);
  gpu::FrameConstants fc{};
  matrixToFloat(camToWorld, fc.cameraToWorld);
  matrixToFloat(camToCamera, fc.cameraToCamera);
  matrixToFloat(prevCameraToCamera ? *prevCameraToCamera : camToCamera, fc.prevCameraToCamera);
  const Lens& lens = scene.camera.lens[size_t(sf)];
  const Lens& prevLens = scene.camera.lens[size_t(std::max(0, std::min(frame - 1, scene.frames - 1)))];
  fc.tanHalfFovY = lens.tanHalfFovY;
  fc.shiftX = lens.shiftX;
  fc.shiftY = lens.shiftY;
  fc.prevTanHalfFovY = prevLens.tanHalfFovY;
  fc.prevShiftX = prevLens.shiftX;
  fc.prevShiftY = prevLens.shiftY;
  fc.orthographic = scene.camera.orthographic ? 1 : 0;
  fc.aspect = float(shape.width) / float(shape.height);
  fc.nearClip = scene.camera.nearClip;
  fc.farClip = scene.camera.farClip;
  fc.width = shape.width;
  fc.height = shape.height;
  fc.frame = frame;
  fc.seed = int32_t(seed);
  fc.havePrev = prevCameraToCamera ? 1 : 0;
  fc.meshCount = int32_t(shape.meshCount);
  fc.triangleCount = int(shape.triangleCount);
  fc.vplClamp = scene.vplClamp;
  return fc;
}

void writeFrameConstants(GpuResources& R, const gpu::FrameConstants& fc) {
  std::memcpy(R.buffers[bFrame].mapped, &fc, sizeof fc);
}

void stageEmitters(GpuResources& R, const EmitterSet& set, const std::vector<float>& records) {
  std::memcpy(R.staging[bEmitters].mapped, records.data(), records.size() * sizeof(float));
  float* alias = static_cast<float*>(R.staging[bAlias].mapped);
  for (int i = 0; i < set.size(); ++i) {
    float probability = set.aliasProbabilities()[i];
    int index = set.aliasIndices()[i];
    alias[ALIAS_FLOATS * i] = probability;
    std::memcpy(&alias[ALIAS_FLOATS * i + 1], &index, 4);
  }
}

}  // namespace vr
