// Recording and running a command buffer: begin it, the barriers and copies between passes,
// submit it and wait (each submission's results are read at once), and the timestamps a
// submission writes between its passes (GpuTimer).
#pragma once
#include <chrono>
#include <string>
#include <utility>
#include <vector>

#include "vk_context.h"

namespace vr {

inline constexpr VkPipelineStageFlags kComputeStage = VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT;
inline constexpr VkPipelineStageFlags kTransferStage = VK_PIPELINE_STAGE_TRANSFER_BIT;
inline constexpr VkAccessFlags kShaderReadWrite = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT;

void memoryBarrier(VkCommandBuffer cmd, VkPipelineStageFlags src, VkAccessFlags srcAccess, VkPipelineStageFlags dst,
                   VkAccessFlags dstAccess);
// The first `bytes` of `from` into `to` (nothing for 0 bytes).
void copyBuffer(VkCommandBuffer cmd, const Buffer& from, const Buffer& to, VkDeviceSize bytes);
// Resets `cmd` and begins it for one submission.
void beginCommands(VkCommandBuffer cmd);
void endCommands(VkCommandBuffer cmd);
// Runs a recorded command buffer and waits on `fence` (left unsignalled again).
void submitAndWait(const VulkanContext& vk, VkCommandBuffer cmd, VkFence fence, const char* what);

double hostMs(std::chrono::steady_clock::time_point since);
// CPU ms of all of this process's threads so far (a CPU device's work runs on them).
double processCpuMs();

// Timestamps around a submission's passes: start() writes the first, each stamp(name) one that
// ends the interval `name`; intervals() reads them after the submission (milliseconds). With no
// query pool (the queue has no timestamps) it records nothing.
class GpuTimer {
 public:
  GpuTimer(const VulkanContext& vk, VkQueryPool pool, VkCommandBuffer cmd) : vk_(vk), pool_(pool), cmd_(cmd) {}
  void start(uint32_t queries);
  void stamp(const char* name);
  std::vector<std::pair<std::string, double>> intervals() const;

 private:
  const VulkanContext& vk_;
  VkQueryPool pool_;
  VkCommandBuffer cmd_;
  uint32_t written_ = 0;
  std::vector<std::string> names_;   // of the interval ending at each timestamp after the first
};

}  // namespace vr
