#include "pass_recorder.h"

#include <algorithm>
#include <climits>

#include "gpu_submit.h"

namespace vr {
namespace {

// The pass's writes visible to the next pass's reads and writes and to the read-back copies.
void afterPass(VkCommandBuffer cmd) {
  memoryBarrier(cmd, kComputeStage, VK_ACCESS_SHADER_WRITE_BIT, kComputeStage | kTransferStage,
                kShaderReadWrite | VK_ACCESS_TRANSFER_READ_BIT);
}

}  // namespace

void PassRecorder::bind(VkCommandBuffer cmd, Pass p) const {
  vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, R_.pipelines[p]);
  vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, R_.pipelineLayout, 0, 1, &R_.sets[p], 0, nullptr);
}

void PassRecorder::perPixel(VkCommandBuffer cmd, Pass p) const {
  bind(cmd, p);
  vkCmdDispatch(cmd, shape_.groupsX, shape_.groupsY, 1);
  afterPass(cmd);
}

void PassRecorder::reference(VkCommandBuffer cmd) const {
  bind(cmd, kReference);
  for (int begin = 0; begin < shape_.spp; begin += kReferenceChunk) {
    gpu::ReferenceChunk chunk{begin, std::min(shape_.spp, begin + kReferenceChunk)};
    vkCmdPushConstants(cmd, R_.pipelineLayout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof chunk, &chunk);
    vkCmdDispatch(cmd, shape_.groupsX, shape_.groupsY, 1);
    afterPass(cmd);
  }
}

void PassRecorder::vpl(VkCommandBuffer cmd) const {
  bind(cmd, kVpl);
  vkCmdDispatch(cmd, uint32_t((shape_.vplPaths + 63) / 64), 1, 1);
  memoryBarrier(cmd, kComputeStage, VK_ACCESS_SHADER_WRITE_BIT, kTransferStage, VK_ACCESS_TRANSFER_READ_BIT);
  copyBuffer(cmd, R_.buffers[bVplOut], R_.readVpl, size_t(shape_.vplPaths) * VPL_OUT_VEC4S * kVec4Bytes);
  copyBuffer(cmd, R_.buffers[bCounters], R_.readCounters, kCounterBytes);
  memoryBarrier(cmd, kTransferStage, VK_ACCESS_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
}

void PassRecorder::store(VkCommandBuffer cmd, bool gbufferTraced) const {
  const size_t N = shape_.pixels;
  copyBuffer(cmd, R_.buffers[bResSpatial], R_.buffers[bResStored], N * RESERVOIR_VEC4S * kVec4Bytes);
  if (gbufferTraced) copyBuffer(cmd, R_.buffers[bGbuf], R_.buffers[bGbufPrev], N * GBUFFER_TEXEL_VEC4S * kVec4Bytes);
  copyBuffer(cmd, R_.buffers[bOutColor], R_.readColor, N * OUTPUT_TEXEL_VEC4S * kVec4Bytes);
  copyBuffer(cmd, R_.buffers[bOutAux], R_.readAux, N * OUTPUT_TEXEL_VEC4S * kVec4Bytes);
  // Every frame, traced or kept (a kept G-buffer is the frame's own: the same scene frame).
  copyBuffer(cmd, R_.buffers[bGbuf], R_.readGbuf, N * GBUFFER_TEXEL_VEC4S * kVec4Bytes);
  if (shape_.reference) copyBuffer(cmd, R_.buffers[bOutVariance], R_.readVariance, N * OUTPUT_TEXEL_VEC4S * kVec4Bytes);
  copyBuffer(cmd, R_.buffers[bCounters], R_.readCounters, kCounterBytes);
  memoryBarrier(cmd, kTransferStage, VK_ACCESS_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
}

void PassRecorder::rawRayPixels(VkCommandBuffer cmd) const {
  memoryBarrier(cmd, kComputeStage | kTransferStage, VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_READ_BIT,
                kTransferStage, VK_ACCESS_TRANSFER_WRITE_BIT);
  // the two counters raw_rays.comp counts in: the pixels listed, the visible rays
  vkCmdFillBuffer(cmd, R_.buffers[bCounters].buffer, sizeof(uint32_t) * COUNTER_RAW_PIXELS, 2 * sizeof(uint32_t), 0);
  memoryBarrier(cmd, kTransferStage, VK_ACCESS_TRANSFER_WRITE_BIT, kComputeStage, kShaderReadWrite);
  bind(cmd, kRawRays);
  gpu::RawRays listPixels{0, 0};
  vkCmdPushConstants(cmd, R_.pipelineLayout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof listPixels, &listPixels);
  vkCmdDispatch(cmd, uint32_t((shape_.pixels + 63) / 64), 1, 1);
  memoryBarrier(cmd, kComputeStage, VK_ACCESS_SHADER_WRITE_BIT, kComputeStage, kShaderReadWrite);
}

void PassRecorder::rawRays(VkCommandBuffer cmd, uint64_t rays) const {
  gpu::RawRays trace{1, int(std::min<uint64_t>(rays, uint64_t(INT32_MAX)))};
  vkCmdPushConstants(cmd, R_.pipelineLayout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof trace, &trace);
  const uint64_t groups = (uint64_t(trace.rayCount) + 63) / 64;
  const uint32_t groupsX = uint32_t(std::min<uint64_t>(groups, 65535)), groupsY = uint32_t((groups + groupsX - 1) / groupsX);
  vkCmdDispatch(cmd, groupsX, groupsY, 1);
}

}  // namespace vr
