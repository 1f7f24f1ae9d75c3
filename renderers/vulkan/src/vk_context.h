// The Vulkan side of visreuse-vulkan: instance (optionally with the Khronos validation layer
// and a debug messenger that counts its errors), device selection, buffers, compute pipelines,
// timestamp queries. Vulkan 1.2 core, compute only, with subgroup basic and arithmetic operations
// in compute (core properties: desktop GPUs and lavapipe have them); no extension is required. Where the device
// offers VK_KHR_ray_query (with VK_KHR_acceleration_structure and buffer device addresses) and
// the traversal asks for it, those are enabled too.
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

// How rays are traced (render.json "traversal"): the host BVH walked in the shaders, or the
// driver's acceleration structure through VK_KHR_ray_query. Auto: ray query where offered.
enum class Traversal { Auto, BvhCompute, RayQuery };
const char* traversalName(Traversal t);
bool parseTraversal(const std::string& name, Traversal& out);

struct DeviceInfo {
  int index = 0;
  std::string name, type, driverName, driverInfo, apiVersion;
  uint32_t driverVersion = 0, vendorId = 0, deviceId = 0;
  bool compute = false, vulkan12 = false;
  bool rayQuery = false;          // the extensions and features the ray-query traversal needs
  std::string rayQueryMissing;    // else what of them is missing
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
  // traversal RayQuery on a device without it throws, naming the device and what it lacks.
  VulkanContext(const std::string& device, bool validate, Traversal traversal = Traversal::BvhCompute);
  ~VulkanContext();
  VulkanContext(const VulkanContext&) = delete;
  VulkanContext& operator=(const VulkanContext&) = delete;

  static std::vector<DeviceInfo> listDevices();
  // Destroys the device now (its teardown is validated too) while the messenger still counts.
  void releaseDevice();

  // Usage with VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT allocates addressable memory.
  Buffer createBuffer(VkDeviceSize size, VkBufferUsageFlags usage, bool hostVisible);
  VkDeviceAddress address(const Buffer& b) const;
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
  Traversal traversal = Traversal::BvhCompute;   // the one chosen (never Auto)
  uint32_t scratchAlignment = 1;                 // minAccelerationStructureScratchOffsetAlignment

 private:
  VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
  VkPhysicalDeviceMemoryProperties memory_{};
  uint32_t memoryType(uint32_t bits, VkMemoryPropertyFlags want, VkMemoryPropertyFlags fallback);
};

void check(VkResult r, const char* what);

}  // namespace vr
