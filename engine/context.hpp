#pragma once
// The Vulkan instance, the chosen physical device, one compute queue and the validation
// message sink. Everything else in the engine hangs off a Context.
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <vulkan/vulkan.h>

#include "engine/kernel_variant.hpp"
#include "engine/memory.hpp"

namespace epc {

class Allocator;
class KernelCache;

struct DeviceInfo {
  uint32_t index = 0;
  std::string name;
  VkPhysicalDeviceType type = VK_PHYSICAL_DEVICE_TYPE_OTHER;
  uint32_t api_version = 0;
  bool has_compute_queue = false;
  VkDeviceSize device_memory = 0;  // usable_device_memory(): the largest device-local heap or its budget

  std::string type_name() const;
};

// What device selection checks, gathered from the driver; a plain struct so that tests can
// pass made-up devices.
struct DeviceCandidate {
  DeviceInfo info;
  SubgroupInfo subgroups;
};

// Empty when EPC-VK can run on the device, else everything it lacks, separated by "; ": a
// compute queue, Vulkan 1.1, subgroup basic and arithmetic operations, the forced kernel
// variant, kMinDeviceMemory of device memory.
std::string device_unsuitable(const DeviceCandidate& d, std::optional<KernelVariant> kernels);
// Indices into `devices`, best first: discrete, integrated, virtual GPU, CPU, other; the
// loader's order among devices of one type.
std::vector<uint32_t> rank_devices(const std::vector<DeviceInfo>& devices);

struct ContextOptions {
  std::optional<uint32_t> device;  // index into list_devices(); unset = best device
  bool validation = false;         // Khronos validation layer + message sink
  std::optional<KernelVariant> kernels;  // unset = the device's default (kernel_variant.hpp)
  MemoryMode memory = MemoryMode::Auto;  // the memory policy (memory.hpp)

  // EPC_DEVICE=N picks the device, EPC_VALIDATION=1 turns validation on, EPC_KERNELS=lanes8 |
  // tiled | generic forces a kernel variant, EPC_MEMORY=auto | unified | discrete the memory
  // policy (discrete on lavapipe emulates a discrete GPU: staging copies, nothing host-mapped).
  static ContextOptions from_env();
};

class Context {
 public:
  explicit Context(const ContextOptions& options = ContextOptions::from_env());
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;

  // All Vulkan devices of this machine, in the loader's order (the index --device takes).
  static std::vector<DeviceInfo> list_devices();
  // Without a requested device, the context takes the first usable device in rank_devices()
  // order; these are the ones passed over on the way, each with why (also printed to stderr).
  // A requested device that is unusable is an error naming it and what it lacks.
  const std::vector<std::string>& skipped_devices() const { return skipped_; }

  VkInstance instance() const { return instance_; }
  VkPhysicalDevice physical_device() const { return physical_; }
  VkDevice device() const { return device_; }
  VkQueue queue() const { return queue_; }
  uint32_t queue_family() const { return queue_family_; }
  const DeviceInfo& info() const { return info_; }
  // "NAME (TYPE; kernels VARIANT; memory MODE)": what the apps print at start.
  std::string summary() const;
  const VkPhysicalDeviceLimits& limits() const { return properties_.limits; }
  const VkPhysicalDeviceProperties& properties() const { return properties_; }
  bool validation_enabled() const { return validation_; }
  bool timestamps_supported() const { return timestamps_supported_; }
  const SubgroupInfo& subgroups() const { return subgroups_; }

  // The kernel family the heavy ops record (see kernel_variant.hpp). set_kernel_variant throws
  // when the device cannot run it; it affects graphs recorded afterwards (tests use it to run
  // every supported variant).
  KernelVariant kernel_variant() const { return kernel_variant_; }
  void set_kernel_variant(KernelVariant v);
  std::vector<KernelVariant> supported_kernel_variants() const { return epc::supported_kernel_variants(subgroups_); }

  Allocator& allocator() { return *allocator_; }
  KernelCache& kernels() { return *kernels_; }

  // Names what the engine is doing (e.g. the pipeline being built), appended to validation
  // messages so that they point at a shader; empty when idle.
  void set_activity(std::string what);

  // Validation messages (warnings and errors) received since the last take.
  size_t validation_message_count() const;
  std::vector<std::string> take_validation_messages();

  // Submits one command buffer to the queue and waits for it (a fence per call).
  void submit_and_wait(VkCommandBuffer cmd);
  VkCommandPool command_pool() const { return command_pool_; }

 private:
  // Opens one physical device (checks, logical device, queue, pools); throws Error saying what
  // the device lacks. close_device() undoes a partial open.
  void open_device(VkPhysicalDevice pd, const DeviceInfo& info, const ContextOptions& options);
  void close_device();

  static VKAPI_ATTR VkBool32 VKAPI_CALL debug_callback(VkDebugUtilsMessageSeverityFlagBitsEXT,
                                                       VkDebugUtilsMessageTypeFlagsEXT,
                                                       const VkDebugUtilsMessengerCallbackDataEXT*,
                                                       void*);

  VkInstance instance_ = VK_NULL_HANDLE;
  VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
  VkPhysicalDevice physical_ = VK_NULL_HANDLE;
  VkDevice device_ = VK_NULL_HANDLE;
  VkQueue queue_ = VK_NULL_HANDLE;
  uint32_t queue_family_ = 0;
  VkCommandPool command_pool_ = VK_NULL_HANDLE;
  VkPhysicalDeviceProperties properties_{};
  DeviceInfo info_;
  bool validation_ = false;
  bool timestamps_supported_ = false;
  SubgroupInfo subgroups_;
  KernelVariant kernel_variant_ = KernelVariant::Generic;
  std::vector<std::string> skipped_;

  mutable std::mutex messages_mutex_;
  std::vector<std::string> messages_;
  std::string activity_;

  std::unique_ptr<Allocator> allocator_;
  std::unique_ptr<KernelCache> kernels_;
};

}  // namespace epc
