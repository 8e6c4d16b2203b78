#include "engine/context.hpp"

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <utility>

#include "engine/error.hpp"
#include "engine/kernel.hpp"
#include "engine/memory.hpp"

namespace epc {
namespace {

constexpr const char* kValidationLayer = "VK_LAYER_KHRONOS_validation";
constexpr const char* kNoDeviceHint =
    "install a Vulkan driver; for the CPU driver (lavapipe) on Debian: apt-get install "
    "mesa-vulkan-drivers libvulkan1";

int type_rank(VkPhysicalDeviceType t) {
  switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return 0;
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return 1;
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return 2;
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return 3;
    default: return 4;
  }
}

bool layer_available(const char* name) {
  uint32_t n = 0;
  vkEnumerateInstanceLayerProperties(&n, nullptr);
  std::vector<VkLayerProperties> layers(n);
  vkEnumerateInstanceLayerProperties(&n, layers.data());
  return std::any_of(layers.begin(), layers.end(),
                     [&](const VkLayerProperties& l) { return std::strcmp(l.layerName, name) == 0; });
}

VkInstance create_instance(bool validation, const void* next) {
  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.pApplicationName = "epc-vk";
  app.pEngineName = "epc-vk";
  app.apiVersion = VK_API_VERSION_1_1;
  std::vector<const char*> layers, extensions;
  if (validation) {
    if (!layer_available(kValidationLayer))
      throw Error(std::string("EPC_VALIDATION=1 but ") + kValidationLayer +
                  " is not installed (Debian package: vulkan-validationlayers)");
    layers.push_back(kValidationLayer);
    extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
  }
  VkInstanceCreateInfo ci{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  ci.pNext = next;
  ci.pApplicationInfo = &app;
  ci.enabledLayerCount = static_cast<uint32_t>(layers.size());
  ci.ppEnabledLayerNames = layers.data();
  ci.enabledExtensionCount = static_cast<uint32_t>(extensions.size());
  ci.ppEnabledExtensionNames = extensions.data();
  VkInstance instance = VK_NULL_HANDLE;
  VkResult r = vkCreateInstance(&ci, nullptr, &instance);
  if (r == VK_ERROR_INCOMPATIBLE_DRIVER || r == VK_ERROR_INITIALIZATION_FAILED)
    throw Error(std::string("no Vulkan driver found (vkCreateInstance: ") + vk_result_name(r) +
                "); " + kNoDeviceHint);
  vk_check(r, "vkCreateInstance");
  return instance;
}

std::vector<VkPhysicalDevice> physical_devices(VkInstance instance) {
  uint32_t n = 0;
  vkEnumeratePhysicalDevices(instance, &n, nullptr);
  std::vector<VkPhysicalDevice> devs(n);
  if (n) vk_check(vkEnumeratePhysicalDevices(instance, &n, devs.data()), "vkEnumeratePhysicalDevices");
  return devs;
}

std::optional<uint32_t> compute_family(VkPhysicalDevice pd) {
  uint32_t n = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(pd, &n, nullptr);
  std::vector<VkQueueFamilyProperties> fams(n);
  vkGetPhysicalDeviceQueueFamilyProperties(pd, &n, fams.data());
  // Prefer a compute-only family (async compute on GPUs), else any family with compute.
  for (uint32_t i = 0; i < n; ++i)
    if ((fams[i].queueFlags & VK_QUEUE_COMPUTE_BIT) && !(fams[i].queueFlags & VK_QUEUE_GRAPHICS_BIT))
      return i;
  for (uint32_t i = 0; i < n; ++i)
    if (fams[i].queueFlags & VK_QUEUE_COMPUTE_BIT) return i;
  return std::nullopt;
}

DeviceInfo describe(VkPhysicalDevice pd, uint32_t index) {
  VkPhysicalDeviceProperties p;
  vkGetPhysicalDeviceProperties(pd, &p);
  DeviceInfo info;
  info.index = index;
  info.name = p.deviceName;
  info.type = p.deviceType;
  info.api_version = p.apiVersion;
  info.has_compute_queue = compute_family(pd).has_value();
  return info;
}

}  // namespace

std::string DeviceInfo::type_name() const {
  switch (type) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return "discrete GPU";
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return "integrated GPU";
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return "virtual GPU";
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return "CPU";
    default: return "other";
  }
}

ContextOptions ContextOptions::from_env() {
  ContextOptions o;
  if (const char* d = std::getenv("EPC_DEVICE"); d && *d) {
    char* end = nullptr;
    long v = std::strtol(d, &end, 10);
    if (*end != '\0' || v < 0) throw Error(std::string("EPC_DEVICE must be a device index, got '") + d + "'");
    o.device = static_cast<uint32_t>(v);
  }
  if (const char* v = std::getenv("EPC_VALIDATION"); v && std::strcmp(v, "0") != 0 && *v)
    o.validation = true;
  if (const char* k = std::getenv("EPC_KERNELS"); k && *k) {
    o.kernels = parse_kernel_variant(k);
    if (!o.kernels) throw Error(std::string("EPC_KERNELS must be lanes8, tiled or generic, got '") + k + "'");
  }
  return o;
}

std::vector<DeviceInfo> Context::list_devices() {
  VkInstance instance = create_instance(false, nullptr);
  std::vector<DeviceInfo> out;
  auto devs = physical_devices(instance);
  for (uint32_t i = 0; i < devs.size(); ++i) out.push_back(describe(devs[i], i));
  vkDestroyInstance(instance, nullptr);
  return out;
}

VKAPI_ATTR VkBool32 VKAPI_CALL Context::debug_callback(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                       VkDebugUtilsMessageTypeFlagsEXT,
                                                       const VkDebugUtilsMessengerCallbackDataEXT* data,
                                                       void* user) {
  auto* self = static_cast<Context*>(user);
  std::string level = (severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT) ? "error" : "warning";
  std::lock_guard lock(self->messages_mutex_);
  std::string m = "[validation " + level + "] " + (data->pMessage ? data->pMessage : "");
  if (!self->activity_.empty()) m += " (while " + self->activity_ + ")";
  self->messages_.push_back(std::move(m));
  return VK_FALSE;
}

Context::Context(const ContextOptions& options) : validation_(options.validation) {
  VkDebugUtilsMessengerCreateInfoEXT dbg{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
  dbg.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
  dbg.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                    VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
  dbg.pfnUserCallback = &Context::debug_callback;
  dbg.pUserData = this;
  // Synchronization validation checks that the recorder's barriers cover every hazard.
  VkValidationFeatureEnableEXT enables[] = {VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT};
  VkValidationFeaturesEXT features{VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT};
  features.enabledValidationFeatureCount = 1;
  features.pEnabledValidationFeatures = enables;
  features.pNext = &dbg;
  instance_ = create_instance(validation_, validation_ ? &features : nullptr);

  try {
    if (validation_) {
      auto create = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
          vkGetInstanceProcAddr(instance_, "vkCreateDebugUtilsMessengerEXT"));
      if (!create) throw Error("validation requested but vkCreateDebugUtilsMessengerEXT is missing");
      vk_check(create(instance_, &dbg, nullptr, &messenger_), "vkCreateDebugUtilsMessengerEXT");
    }

    auto devs = physical_devices(instance_);
    if (devs.empty()) throw Error(std::string("no Vulkan device found; ") + kNoDeviceHint);
    uint32_t chosen = 0;
    if (options.device) {
      if (*options.device >= devs.size())
        throw Error("device " + std::to_string(*options.device) + " requested but only " +
                    std::to_string(devs.size()) + " Vulkan device(s) exist (epc-bench --list-devices)");
      chosen = *options.device;
      if (!compute_family(devs[chosen]))
        throw Error("device " + std::to_string(chosen) + " has no compute queue");
    } else {
      int best = 1 << 30;
      bool found = false;
      for (uint32_t i = 0; i < devs.size(); ++i) {
        VkPhysicalDeviceProperties p;
        vkGetPhysicalDeviceProperties(devs[i], &p);
        if (!compute_family(devs[i]) || p.apiVersion < VK_API_VERSION_1_1) continue;
        if (type_rank(p.deviceType) < best) { best = type_rank(p.deviceType); chosen = i; found = true; }
      }
      if (!found) throw Error(std::string("no Vulkan 1.1 device with a compute queue found; ") + kNoDeviceHint);
    }
    physical_ = devs[chosen];
    info_ = describe(physical_, chosen);
    vkGetPhysicalDeviceProperties(physical_, &properties_);
    if (properties_.apiVersion < VK_API_VERSION_1_1)
      throw Error("device '" + info_.name + "' supports only Vulkan " +
                  std::to_string(VK_API_VERSION_MAJOR(properties_.apiVersion)) + "." +
                  std::to_string(VK_API_VERSION_MINOR(properties_.apiVersion)) + "; EPC-VK needs 1.1");

    // Every variant uses subgroup basic and arithmetic operations (the warp's max |dy|);
    // lanes8 needs shuffles and 8 lanes on top (kernel_variant.hpp).
    subgroups_ = query_subgroups(physical_);
    if (!subgroups_.basic || !subgroups_.arithmetic)
      throw Error("device '" + info_.name + "' lacks subgroup basic and arithmetic operations in compute shaders, "
                  "which the kernels use");
    kernel_variant_ = options.kernels ? *options.kernels : default_kernel_variant(subgroups_);
    if (std::string why = kernel_variant_unsupported(subgroups_, kernel_variant_); !why.empty())
      throw Error("EPC_KERNELS=" + std::string(kernel_variant_name(kernel_variant_)) + " cannot run on device '" +
                  info_.name + "': " + why);

    queue_family_ = *compute_family(physical_);
    uint32_t nf = 0;
    vkGetPhysicalDeviceQueueFamilyProperties(physical_, &nf, nullptr);
    std::vector<VkQueueFamilyProperties> fams(nf);
    vkGetPhysicalDeviceQueueFamilyProperties(physical_, &nf, fams.data());
    timestamps_supported_ = fams[queue_family_].timestampValidBits > 0 && properties_.limits.timestampPeriod > 0;

    float priority = 1.0f;
    VkDeviceQueueCreateInfo qci{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
    qci.queueFamilyIndex = queue_family_;
    qci.queueCount = 1;
    qci.pQueuePriorities = &priority;
    VkDeviceCreateInfo dci{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
    dci.queueCreateInfoCount = 1;
    dci.pQueueCreateInfos = &qci;
    vk_check(vkCreateDevice(physical_, &dci, nullptr, &device_), "vkCreateDevice");
    vkGetDeviceQueue(device_, queue_family_, 0, &queue_);

    VkCommandPoolCreateInfo pci{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
    pci.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
    pci.queueFamilyIndex = queue_family_;
    vk_check(vkCreateCommandPool(device_, &pci, nullptr, &command_pool_), "vkCreateCommandPool");

    allocator_ = std::make_unique<Allocator>(*this);
    kernels_ = std::make_unique<KernelCache>(*this);
  } catch (...) {
    kernels_.reset();
    allocator_.reset();
    if (command_pool_) vkDestroyCommandPool(device_, command_pool_, nullptr);
    if (device_) vkDestroyDevice(device_, nullptr);
    if (messenger_) {
      auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
          vkGetInstanceProcAddr(instance_, "vkDestroyDebugUtilsMessengerEXT"));
      if (destroy) destroy(instance_, messenger_, nullptr);
    }
    vkDestroyInstance(instance_, nullptr);
    throw;
  }
}

Context::~Context() {
  if (device_) vkDeviceWaitIdle(device_);
  kernels_.reset();
  allocator_.reset();
  if (command_pool_) vkDestroyCommandPool(device_, command_pool_, nullptr);
  if (device_) vkDestroyDevice(device_, nullptr);
  if (messenger_) {
    auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance_, "vkDestroyDebugUtilsMessengerEXT"));
    if (destroy) destroy(instance_, messenger_, nullptr);
  }
  if (instance_) vkDestroyInstance(instance_, nullptr);
}

void Context::set_kernel_variant(KernelVariant v) {
  if (std::string why = kernel_variant_unsupported(subgroups_, v); !why.empty())
    throw Error("kernel variant " + std::string(kernel_variant_name(v)) + " cannot run on device '" + info_.name +
                "': " + why);
  kernel_variant_ = v;
}

void Context::set_activity(std::string what) {
  std::lock_guard lock(messages_mutex_);
  activity_ = std::move(what);
}

size_t Context::validation_message_count() const {
  std::lock_guard lock(messages_mutex_);
  return messages_.size();
}

std::vector<std::string> Context::take_validation_messages() {
  std::lock_guard lock(messages_mutex_);
  return std::exchange(messages_, {});
}

void Context::submit_and_wait(VkCommandBuffer cmd) {
  VkFenceCreateInfo fci{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  VkFence fence;
  vk_check(vkCreateFence(device_, &fci, nullptr, &fence), "vkCreateFence");
  VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  si.commandBufferCount = 1;
  si.pCommandBuffers = &cmd;
  VkResult r = vkQueueSubmit(queue_, 1, &si, fence);
  if (r == VK_SUCCESS) r = vkWaitForFences(device_, 1, &fence, VK_TRUE, UINT64_MAX);
  vkDestroyFence(device_, fence, nullptr);
  vk_check(r, "queue submit");
}

}  // namespace epc
