// The Vulkan side of visreuse-vulkan: instance (optionally with the Khronos validation layer
// and a debug messenger that counts its errors), device selection, buffers, compute pipelines,
// timestamp queries. Vulkan 1.2 core, compute only; no extension is required.
#pragma once
#include <vulkan/vulkan.h>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace vr {

struct VulkanError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct DeviceInfo {
  int index = 0;
  std::string name, type, driverName, driverInfo, apiVersion;
  uint32_t driverVersion = 0, vendorId = 0, deviceId = 0;
  bool compute = false, vulkan12 = false, rayQuery = false;
};

struct Buffer {
  VkBuffer buffer = VK_NULL_HANDLE;
  VkDeviceMemory memory = VK_NULL_HANDLE;
  VkDeviceSize size = 0;
  void* mapped = nullptr;   // host-visible buffers stay mapped
};

struct ValidationCounts {
  bool enabled = false;
  uint64_t errors = 0, warnings = 0;
  std::vector<std::string> firstErrors;   // the first few messages, for render.json
};

class VulkanContext {
 public:
  // device: "" (the first GPU, else the first device), an index, or a name substring.
  VulkanContext(const std::string& device, bool validate);
  ~VulkanContext();
  VulkanContext(const VulkanContext&) = delete;
  VulkanContext& operator=(const VulkanContext&) = delete;

  static std::vector<DeviceInfo> listDevices();
  // Destroys the device now (its teardown is validated too) while the messenger still counts.
  void releaseDevice();

  Buffer createBuffer(VkDeviceSize size, VkBufferUsageFlags usage, bool hostVisible);
  void destroy(Buffer& b);
  VkShaderModule shaderModule(const uint32_t* code, size_t bytes);

  VkInstance instance = VK_NULL_HANDLE;
  VkPhysicalDevice physical = VK_NULL_HANDLE;
  VkDevice device = VK_NULL_HANDLE;
  VkQueue queue = VK_NULL_HANDLE;
  uint32_t queueFamily = 0;
  VkPhysicalDeviceProperties properties{};
  DeviceInfo info;
  uint32_t timestampValidBits = 0;
  ValidationCounts validation;

 private:
  VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
  VkPhysicalDeviceMemoryProperties memory_{};
  uint32_t memoryType(uint32_t bits, VkMemoryPropertyFlags want, VkMemoryPropertyFlags fallback);
};

void check(VkResult r, const char* what);

}  // namespace vr
