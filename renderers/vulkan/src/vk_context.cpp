#include "vk_context.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstring>
#include <cstdlib>
#include <iostream>
#include <iterator>

namespace vr {

void check(VkResult r, const char* what) {
  if (r != VK_SUCCESS) throw VulkanError(std::string(what) + " failed (VkResult " + std::to_string(int(r)) + ")");
}

const char* traversalName(Traversal t) {
  switch (t) {
    case Traversal::Auto: return "auto";
    case Traversal::BvhCompute: return "bvh-compute";
    case Traversal::RayQuery: return "ray-query";
  }
  return "?";
}

bool parseTraversal(const std::string& name, Traversal& out) {
  for (Traversal t : {Traversal::Auto, Traversal::BvhCompute, Traversal::RayQuery})
    if (name == traversalName(t)) {
      out = t;
      return true;
    }
  return false;
}

namespace {

const char* const kRayQueryExtensions[] = {VK_KHR_ACCELERATION_STRUCTURE_EXTENSION_NAME, VK_KHR_RAY_QUERY_EXTENSION_NAME,
                                           VK_KHR_DEFERRED_HOST_OPERATIONS_EXTENSION_NAME};

VKAPI_ATTR VkBool32 VKAPI_CALL onMessage(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                         VkDebugUtilsMessageTypeFlagsEXT, const VkDebugUtilsMessengerCallbackDataEXT* data,
                                         void* user) {
  auto* counts = static_cast<ValidationCounts*>(user);
  const char* msg = data && data->pMessage ? data->pMessage : "";
  if (severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT) {
    ++counts->errors;
    if (counts->firstErrors.size() < 8) counts->firstErrors.emplace_back(msg);
    std::cerr << "visreuse-vulkan: validation error: " << msg << "\n";
  } else if (severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT) {
    ++counts->warnings;
    std::cerr << "visreuse-vulkan: validation warning: " << msg << "\n";
  }
  return VK_FALSE;
}

bool hasInstanceExtension(const char* name) {
  uint32_t n = 0;
  vkEnumerateInstanceExtensionProperties(nullptr, &n, nullptr);
  std::vector<VkExtensionProperties> ext(n);
  vkEnumerateInstanceExtensionProperties(nullptr, &n, ext.data());
  for (auto& e : ext)
    if (std::strcmp(e.extensionName, name) == 0) return true;
  return false;
}

bool hasLayer(const char* name) {
  uint32_t n = 0;
  vkEnumerateInstanceLayerProperties(&n, nullptr);
  std::vector<VkLayerProperties> layers(n);
  vkEnumerateInstanceLayerProperties(&n, layers.data());
  for (auto& l : layers)
    if (std::strcmp(l.layerName, name) == 0) return true;
  return false;
}

VkInstance makeInstance(bool validate, bool debugUtils, VkDebugUtilsMessengerCreateInfoEXT* messengerInfo) {
  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.pApplicationName = "visreuse-vulkan";
  app.apiVersion = VK_API_VERSION_1_2;
  std::vector<const char*> layers, extensions;
  if (validate) {
    if (!hasLayer("VK_LAYER_KHRONOS_validation"))
      throw VulkanError("--validate: VK_LAYER_KHRONOS_validation is not installed (apt: vulkan-validationlayers)");
    layers.push_back("VK_LAYER_KHRONOS_validation");
  }
  if (debugUtils) extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
  VkInstanceCreateInfo ci{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
#ifdef VK_KHR_portability_enumeration
  if (hasInstanceExtension(VK_KHR_PORTABILITY_ENUMERATION_EXTENSION_NAME)) {
    extensions.push_back(VK_KHR_PORTABILITY_ENUMERATION_EXTENSION_NAME);
    ci.flags |= VK_INSTANCE_CREATE_ENUMERATE_PORTABILITY_BIT_KHR;
  }
#endif
  ci.pApplicationInfo = &app;
  ci.enabledLayerCount = uint32_t(layers.size());
  ci.ppEnabledLayerNames = layers.data();
  ci.enabledExtensionCount = uint32_t(extensions.size());
  ci.ppEnabledExtensionNames = extensions.data();
  if (debugUtils && messengerInfo) ci.pNext = messengerInfo;
  VkInstance inst = VK_NULL_HANDLE;
  check(vkCreateInstance(&ci, nullptr, &inst), "vkCreateInstance");
  return inst;
}

const char* typeName(VkPhysicalDeviceType t) {
  switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return "discrete-gpu";
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return "integrated-gpu";
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return "virtual-gpu";
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return "cpu";
    default: return "other";
  }
}

DeviceInfo describe(VkPhysicalDevice pd, int index) {
  DeviceInfo d;
  d.index = index;
  VkPhysicalDeviceProperties p;
  vkGetPhysicalDeviceProperties(pd, &p);
  d.name = p.deviceName;
  d.type = typeName(p.deviceType);
  d.driverVersion = p.driverVersion;
  d.vendorId = p.vendorID;
  d.deviceId = p.deviceID;
  d.vulkan12 = p.apiVersion >= VK_API_VERSION_1_2;
  d.apiVersion = std::to_string(VK_API_VERSION_MAJOR(p.apiVersion)) + "." + std::to_string(VK_API_VERSION_MINOR(p.apiVersion)) +
                 "." + std::to_string(VK_API_VERSION_PATCH(p.apiVersion));
  if (d.vulkan12) {
    VkPhysicalDeviceDriverProperties drv{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DRIVER_PROPERTIES};
    VkPhysicalDeviceProperties2 p2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
    p2.pNext = &drv;
    vkGetPhysicalDeviceProperties2(pd, &p2);
    d.driverName = drv.driverName;
    d.driverInfo = drv.driverInfo;
  }
  uint32_t n = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(pd, &n, nullptr);
  std::vector<VkQueueFamilyProperties> q(n);
  vkGetPhysicalDeviceQueueFamilyProperties(pd, &n, q.data());
  for (auto& f : q) d.compute = d.compute || (f.queueFlags & VK_QUEUE_COMPUTE_BIT);
  uint32_t e = 0;
  vkEnumerateDeviceExtensionProperties(pd, nullptr, &e, nullptr);
  std::vector<VkExtensionProperties> ext(e);
  vkEnumerateDeviceExtensionProperties(pd, nullptr, &e, ext.data());
  for (const char* want : kRayQueryExtensions) {
    bool has = false;
    for (auto& x : ext) has = has || std::strcmp(x.extensionName, want) == 0;
    if (!has) d.rayQueryMissing += std::string(d.rayQueryMissing.empty() ? "" : ", ") + want;
  }
  if (d.rayQueryMissing.empty() && d.vulkan12) {
    VkPhysicalDeviceRayQueryFeaturesKHR rq{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_RAY_QUERY_FEATURES_KHR};
    VkPhysicalDeviceAccelerationStructureFeaturesKHR as{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_ACCELERATION_STRUCTURE_FEATURES_KHR};
    VkPhysicalDeviceVulkan12Features v12{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES};
    as.pNext = &rq;
    v12.pNext = &as;
    VkPhysicalDeviceFeatures2 f2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2};
    f2.pNext = &v12;
    vkGetPhysicalDeviceFeatures2(pd, &f2);
    if (!rq.rayQuery) d.rayQueryMissing = "feature rayQuery";
    else if (!as.accelerationStructure) d.rayQueryMissing = "feature accelerationStructure";
    else if (!v12.bufferDeviceAddress) d.rayQueryMissing = "feature bufferDeviceAddress";
  } else if (!d.vulkan12) {
    d.rayQueryMissing = "Vulkan 1.2";
  }
  d.rayQuery = d.rayQueryMissing.empty();
  return d;
}

std::vector<VkPhysicalDevice> physicalDevices(VkInstance inst) {
  uint32_t n = 0;
  check(vkEnumeratePhysicalDevices(inst, &n, nullptr), "vkEnumeratePhysicalDevices");
  std::vector<VkPhysicalDevice> pds(n);
  if (n) check(vkEnumeratePhysicalDevices(inst, &n, pds.data()), "vkEnumeratePhysicalDevices");
  return pds;
}

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower((unsigned char)c));
  return s;
}

}  // namespace

std::vector<DeviceInfo> VulkanContext::listDevices() {
  VkInstance inst = makeInstance(false, false, nullptr);
  std::vector<DeviceInfo> out;
  auto pds = physicalDevices(inst);
  for (size_t i = 0; i < pds.size(); ++i) out.push_back(describe(pds[i], int(i)));
  vkDestroyInstance(inst, nullptr);
  return out;
}

VulkanContext::VulkanContext(const std::string& want, bool validate, Traversal requested) {
  const bool debugUtils = hasInstanceExtension(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
  const char* envLayers = std::getenv("VK_INSTANCE_LAYERS");
  validation.enabled = validate || (envLayers && std::strstr(envLayers, "VK_LAYER_KHRONOS_validation"));
  VkDebugUtilsMessengerCreateInfoEXT mi{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
  mi.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT;
  mi.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                   VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
  mi.pfnUserCallback = onMessage;
  mi.pUserData = &validation;
  instance = makeInstance(validate, debugUtils, &mi);
  if (debugUtils) {
    auto create = (PFN_vkCreateDebugUtilsMessengerEXT)vkGetInstanceProcAddr(instance, "vkCreateDebugUtilsMessengerEXT");
    if (create) check(create(instance, &mi, nullptr, &messenger_), "vkCreateDebugUtilsMessengerEXT");
  }

  auto pds = physicalDevices(instance);
  if (pds.empty()) throw VulkanError("no Vulkan device (is a driver such as mesa-vulkan-drivers installed?)");
  std::vector<DeviceInfo> infos;
  for (size_t i = 0; i < pds.size(); ++i) infos.push_back(describe(pds[i], int(i)));
  int chosen = -1;
  if (want.empty()) {
    for (auto& d : infos)
      if (chosen < 0 && d.compute && d.vulkan12 && (d.type == "discrete-gpu" || d.type == "integrated-gpu")) chosen = d.index;
    for (auto& d : infos)
      if (chosen < 0 && d.compute && d.vulkan12) chosen = d.index;
  } else if (std::all_of(want.begin(), want.end(), [](char c) { return std::isdigit((unsigned char)c); })) {
    chosen = std::stoi(want);
    if (chosen >= int(infos.size())) throw VulkanError("--device " + want + ": only " + std::to_string(infos.size()) + " devices");
  } else {
    for (auto& d : infos)
      if (chosen < 0 && lower(d.name).find(lower(want)) != std::string::npos) chosen = d.index;
    if (chosen < 0) throw VulkanError("--device " + want + ": no device name contains it (see --list-devices)");
  }
  if (chosen < 0) throw VulkanError("no Vulkan 1.2 device with a compute queue");
  info = infos[chosen];
  if (!info.vulkan12) throw VulkanError("device " + info.name + " is Vulkan " + info.apiVersion + "; 1.2 is required");
  physical = pds[chosen];
  vkGetPhysicalDeviceProperties(physical, &properties);
  vkGetPhysicalDeviceMemoryProperties(physical, &memory_);

  uint32_t n = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(physical, &n, nullptr);
  std::vector<VkQueueFamilyProperties> q(n);
  vkGetPhysicalDeviceQueueFamilyProperties(physical, &n, q.data());
  int family = -1;
  for (uint32_t i = 0; i < n; ++i)   // prefer a compute queue with timestamps
    if ((q[i].queueFlags & VK_QUEUE_COMPUTE_BIT) && (family < 0 || (q[i].timestampValidBits && !q[family].timestampValidBits)))
      family = int(i);
  if (family < 0) throw VulkanError("device " + info.name + " has no compute queue");
  {
    // The passes count their shadow rays with subgroupAdd (shaders/common.glsl).
    VkPhysicalDeviceSubgroupProperties sg{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_PROPERTIES};
    VkPhysicalDeviceProperties2 p2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
    p2.pNext = &sg;
    vkGetPhysicalDeviceProperties2(physical, &p2);
    const VkSubgroupFeatureFlags need = VK_SUBGROUP_FEATURE_BASIC_BIT | VK_SUBGROUP_FEATURE_ARITHMETIC_BIT;
    if (!(sg.supportedStages & VK_SHADER_STAGE_COMPUTE_BIT) || (sg.supportedOperations & need) != need)
      throw VulkanError("device " + info.name + " lacks subgroup basic and arithmetic operations in compute shaders");
  }
  queueFamily = uint32_t(family);
  timestampValidBits = q[family].timestampValidBits;

  if (requested == Traversal::RayQuery && !info.rayQuery)
    throw VulkanError("--traversal ray-query: device " + std::to_string(info.index) + " (" + info.name + ", " +
                      info.driverInfo + ") lacks " + info.rayQueryMissing + " (--traversal bvh-compute runs anywhere)");
  traversal = requested == Traversal::Auto ? (info.rayQuery ? Traversal::RayQuery : Traversal::BvhCompute) : requested;
  const bool rayQuery = traversal == Traversal::RayQuery;
  if (rayQuery) {
    VkPhysicalDeviceAccelerationStructurePropertiesKHR asp{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_ACCELERATION_STRUCTURE_PROPERTIES_KHR};
    VkPhysicalDeviceProperties2 p2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
    p2.pNext = &asp;
    vkGetPhysicalDeviceProperties2(physical, &p2);
    scratchAlignment = std::max<uint32_t>(1, asp.minAccelerationStructureScratchOffsetAlignment);
  }

  float priority = 1.0f;
  VkDeviceQueueCreateInfo qi{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
  qi.queueFamilyIndex = queueFamily;
  qi.queueCount = 1;
  qi.pQueuePriorities = &priority;
  VkDeviceCreateInfo di{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
  di.queueCreateInfoCount = 1;
  di.pQueueCreateInfos = &qi;
  VkPhysicalDeviceRayQueryFeaturesKHR rqf{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_RAY_QUERY_FEATURES_KHR};
  VkPhysicalDeviceAccelerationStructureFeaturesKHR asf{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_ACCELERATION_STRUCTURE_FEATURES_KHR};
  VkPhysicalDeviceVulkan12Features v12{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES};
  if (rayQuery) {
    rqf.rayQuery = VK_TRUE;
    asf.accelerationStructure = VK_TRUE;
    asf.pNext = &rqf;
    v12.bufferDeviceAddress = VK_TRUE;
    v12.pNext = &asf;
    di.pNext = &v12;
    di.enabledExtensionCount = uint32_t(std::size(kRayQueryExtensions));
    di.ppEnabledExtensionNames = kRayQueryExtensions;
  }
  check(vkCreateDevice(physical, &di, nullptr, &device), "vkCreateDevice");
  vkGetDeviceQueue(device, queueFamily, 0, &queue);
}

void VulkanContext::releaseDevice() {
  if (device) vkDestroyDevice(device, nullptr);
  device = VK_NULL_HANDLE;
}

VulkanContext::~VulkanContext() {
  releaseDevice();
  if (messenger_) {
    auto destroy = (PFN_vkDestroyDebugUtilsMessengerEXT)vkGetInstanceProcAddr(instance, "vkDestroyDebugUtilsMessengerEXT");
    if (destroy) destroy(instance, messenger_, nullptr);
  }
  if (instance) vkDestroyInstance(instance, nullptr);
}

uint32_t VulkanContext::memoryType(uint32_t bits, VkMemoryPropertyFlags want, VkMemoryPropertyFlags fallback) {
  for (VkMemoryPropertyFlags flags : {want, fallback})
    for (uint32_t i = 0; i < memory_.memoryTypeCount; ++i)
      if ((bits & (1u << i)) && (memory_.memoryTypes[i].propertyFlags & flags) == flags) return i;
  throw VulkanError("no suitable memory type");
}

Buffer VulkanContext::createBuffer(VkDeviceSize size, VkBufferUsageFlags usage, bool hostVisible) {
  Buffer b;
  b.size = std::max<VkDeviceSize>(size, 16);
  VkBufferCreateInfo bi{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  bi.size = b.size;
  bi.usage = usage;
  bi.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  check(vkCreateBuffer(device, &bi, nullptr, &b.buffer), "vkCreateBuffer");
  VkMemoryRequirements req;
  vkGetBufferMemoryRequirements(device, b.buffer, &req);
  VkMemoryAllocateInfo ai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
  ai.allocationSize = req.size;
  const VkMemoryPropertyFlags host = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
  ai.memoryTypeIndex = hostVisible ? memoryType(req.memoryTypeBits, host | VK_MEMORY_PROPERTY_HOST_CACHED_BIT, host)
                                   : memoryType(req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, 0);
  VkMemoryAllocateFlagsInfo flags{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_FLAGS_INFO};
  if (usage & VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT) {
    flags.flags = VK_MEMORY_ALLOCATE_DEVICE_ADDRESS_BIT;
    ai.pNext = &flags;
  }
  check(vkAllocateMemory(device, &ai, nullptr, &b.memory), "vkAllocateMemory");
  check(vkBindBufferMemory(device, b.buffer, b.memory, 0), "vkBindBufferMemory");
  if (hostVisible) check(vkMapMemory(device, b.memory, 0, VK_WHOLE_SIZE, 0, &b.mapped), "vkMapMemory");
  return b;
}

VkDeviceAddress VulkanContext::address(const Buffer& b) const {
  VkBufferDeviceAddressInfo ai{VK_STRUCTURE_TYPE_BUFFER_DEVICE_ADDRESS_INFO};
  ai.buffer = b.buffer;
  return vkGetBufferDeviceAddress(device, &ai);
}

void VulkanContext::destroy(Buffer& b) {
  if (b.mapped) vkUnmapMemory(device, b.memory);
  if (b.buffer) vkDestroyBuffer(device, b.buffer, nullptr);
  if (b.memory) vkFreeMemory(device, b.memory, nullptr);
  b = Buffer();
}

VkShaderModule VulkanContext::shaderModule(const uint32_t* code, size_t bytes) {
  VkShaderModuleCreateInfo ci{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
  ci.codeSize = bytes;
  ci.pCode = code;
  VkShaderModule m;
  check(vkCreateShaderModule(device, &ci, nullptr, &m), "vkCreateShaderModule");
  return m;
}

}  // namespace vr
