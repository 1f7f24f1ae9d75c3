#include "gpu_submit.h"

#include <ctime>

namespace vr {

void memoryBarrier(VkCommandBuffer cmd, VkPipelineStageFlags src, VkAccessFlags srcAccess, VkPipelineStageFlags dst,
                   VkAccessFlags dstAccess) {
  VkMemoryBarrier b{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  b.srcAccessMask = srcAccess;
  b.dstAccessMask = dstAccess;
  vkCmdPipelineBarrier(cmd, src, dst, 0, 1, &b, 0, nullptr, 0, nullptr);
}

void copyBuffer(VkCommandBuffer cmd, const Buffer& from, const Buffer& to, VkDeviceSize bytes) {
  if (bytes == 0) return;
  VkBufferCopy c{0, 0, bytes};
  vkCmdCopyBuffer(cmd, from.buffer, to.buffer, 1, &c);
}

void beginCommands(VkCommandBuffer cmd) {
  check(vkResetCommandBuffer(cmd, 0), "vkResetCommandBuffer");
  VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  check(vkBeginCommandBuffer(cmd, &bi), "vkBeginCommandBuffer");
}

void endCommands(VkCommandBuffer cmd) { check(vkEndCommandBuffer(cmd), "vkEndCommandBuffer"); }

void submitAndWait(const VulkanContext& vk, VkCommandBuffer cmd, VkFence fence, const char* what) {
  VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  si.commandBufferCount = 1;
  si.pCommandBuffers = &cmd;
  check(vkQueueSubmit(vk.queue, 1, &si, fence), (std::string("vkQueueSubmit (") + what + ")").c_str());
  check(vkWaitForFences(vk.device, 1, &fence, VK_TRUE, UINT64_MAX), (std::string("vkWaitForFences (") + what + ")").c_str());
  check(vkResetFences(vk.device, 1, &fence), "vkResetFences");
}

double hostMs(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - since).count();
}

double processCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) * 1e3 + double(ts.tv_nsec) * 1e-6;
}

void GpuTimer::start(uint32_t queries) {
  if (!pool_) return;
  vkCmdResetQueryPool(cmd_, pool_, 0, queries);
  vkCmdWriteTimestamp(cmd_, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, pool_, written_++);
}

void GpuTimer::stamp(const char* name) {
  if (!pool_) return;
  vkCmdWriteTimestamp(cmd_, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, pool_, written_++);
  names_.emplace_back(name);
}

std::vector<std::pair<std::string, double>> GpuTimer::intervals() const {
  std::vector<std::pair<std::string, double>> out;
  if (!pool_ || written_ == 0) return out;
  std::vector<uint64_t> ts(written_);
  check(vkGetQueryPoolResults(vk_.device, pool_, 0, written_, ts.size() * 8, ts.data(), 8,
                              VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT),
        "vkGetQueryPoolResults");
  const uint64_t mask = vk_.timestampValidBits >= 64 ? ~0ull : ((1ull << vk_.timestampValidBits) - 1);
  for (size_t k = 0; k + 1 < ts.size(); ++k)
    out.emplace_back(names_[k], double((ts[k + 1] - ts[k]) & mask) * vk_.properties.limits.timestampPeriod * 1e-6);
  return out;
}

}  // namespace vr
