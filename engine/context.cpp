#include "engine/context.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <utility>

#include "engine/error.hpp"
#include "engine/format.hpp"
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
  VkPhysicalDeviceMemoryProperties mp;
  vkGetPhysicalDeviceMemoryProperties(pd, &mp);
  info.device_memory = usable_device_memory(mp, query_heap_budgets(pd).budget);
  return info;
}

std::string version_text(uint32_t v) {
  return std::to_string(VK_API_VERSION_MAJOR(v)) + "." + std::to_string(VK_API_VERSION_MINOR(v));
}

std::string device_label(const DeviceInfo& d) {
  return "device " + std::to_string(d.index) + " '" + d.name + "' (" + d.type_name() + ")";
}

}  // namespace

std::string device_unsuitable(const DeviceCandidate& d, std::optional<KernelVariant> kernels) {
  std::vector<std::string> why;
  if (!d.info.has_compute_queue) why.push_back("no compute queue");
  // Every variant uses subgroup basic and arithmetic operations (the warp's max |dy|); lanes8
  // needs shuffles and 8 lanes on top (kernel_variant.hpp). Subgroup properties are 1.1.
  if (d.info.api_version < VK_API_VERSION_1_1) {
    why.push_back("supports only Vulkan " + version_text(d.info.api_version) + "; EPC-VK needs 1.1");
  } else if (!d.subgroups.basic || !d.subgroups.arithmetic) {
    why.push_back("lacks subgroup basic and arithmetic operations in compute shaders, which the kernels use");
  } else if (kernels) {
    if (std::string k = kernel_variant_unsupported(d.subgroups, *kernels); !k.empty())
      why.push_back("EPC_KERNELS=" + std::string(kernel_variant_name(*kernels)) + " cannot run on it: " + k);
  }
  if (d.info.device_memory < kMinDeviceMemory)
    why.push_back("has " + format_bytes(d.info.device_memory) + " of device memory, EPC-VK needs at least " +
                  format_bytes(kMinDeviceMemory));
  std::string out;
  for (const auto& w : why) out += (out.empty() ? "" : "; ") + w;
  return out;
}

std::vector<uint32_t> rank_devices(const std::vector<DeviceInfo>& devices) {
  std::vector<uint32_t> order(devices.size());
  for (uint32_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](uint32_t a, uint32_t b) { return type_rank(devices[a].type) < type_rank(devices[b].type); });
  return order;
}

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
  if (const char* m = std::getenv("EPC_MEMORY"); m && *m) {
    auto mode = parse_memory_mode(m);
    if (!mode) throw Error(std::string("EPC_MEMORY must be auto, unified or discrete, got '") + m + "'");
    o.memory = *mode;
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
    std::vector<DeviceInfo> infos;
    for (uint32_t i = 0; i < devs.size(); ++i) infos.push_back(describe(devs[i], i));
    std::vector<uint32_t> order;
    if (options.device) {
      if (*options.device >= devs.size())
        throw Error("device " + std::to_string(*options.device) + " requested but only " +
                    std::to_string(devs.size()) + " Vulkan device(s) exist (epc-bench --list-devices)");
      order = {*options.device};
    } else {
      order = rank_devices(infos);
    }
    // A requested device is used or refused; otherwise the next in rank order is tried.
    for (uint32_t i : order) {
      try {
        open_device(devs[i], infos[i], options);
        break;
      } catch (const Error& e) {
        close_device();
        if (options.device) throw Error(device_label(infos[i]) + ", requested (--device / EPC_DEVICE): " + e.what());
        skipped_.push_back(device_label(infos[i]) + ": " + e.what());
      }
    }
    if (!device_) {
      std::string why;
      for (const auto& s : skipped_) why += "; " + s;
      throw Error("no usable Vulkan device" + why + "; " + kNoDeviceHint);
    }
    for (const auto& s : skipped_)
      std::fprintf(stderr, "epc: skipped %s; using %s\n", s.c_str(), device_label(info_).c_str());
  } catch (...) {
    close_device();
    if (messenger_) {
      auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
          vkGetInstanceProcAddr(instance_, "vkDestroyDebugUtilsMessengerEXT"));
      if (destroy) destroy(instance_, messenger_, nullptr);
    }
    vkDestroyInstance(instance_, nullptr);
    throw;
  }
}

void Context::open_device(VkPhysicalDevice pd, const DeviceInfo& info, const ContextOptions& options) {
  physical_ = pd;
  info_ = info;
  vkGetPhysicalDeviceProperties(physical_, &properties_);
  subgroups_ = info.api_version >= VK_API_VERSION_1_1 ? query_subgroups(physical_) : SubgroupInfo{};
  if (std::string why = device_unsuitable({info_, subgroups_}, options.kernels); !why.empty()) throw Error(why);
  kernel_variant_ = options.kernels ? *options.kernels : default_kernel_variant(subgroups_);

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

  allocator_ = std::make_unique<Allocator>(*this, AllocatorOptions{options.memory, 0});
  // A device that lists enough memory but cannot hand out the first block is no use either.
  allocator_->reserve_first_block();
  kernels_ = std::make_unique<KernelCache>(*this);
}

void Context::close_device() {
  kernels_.reset();
  allocator_.reset();
  if (command_pool_) vkDestroyCommandPool(device_, command_pool_, nullptr);
  if (device_) vkDestroyDevice(device_, nullptr);
  command_pool_ = VK_NULL_HANDLE;
  device_ = VK_NULL_HANDLE;
  queue_ = VK_NULL_HANDLE;
  physical_ = VK_NULL_HANDLE;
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

std::string Context::summary() const {
  return info_.name + " (" + info_.type_name() + "; kernels " + kernel_variant_name(kernel_variant_) + "; memory " +
         memory_mode_name(allocator_->policy().mode) + ")";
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
