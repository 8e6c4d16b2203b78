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

namespace epc {

class Allocator;
class KernelCache;

struct DeviceInfo {
  uint32_t index = 0;
  std::string name;
  VkPhysicalDeviceType type = VK_PHYSICAL_DEVICE_TYPE_OTHER;
  uint32_t api_version = 0;
  bool has_compute_queue = false;

  std::string type_name() const;
};

struct ContextOptions {
  std::optional<uint32_t> device;  // index into list_devices(); unset = best device
  bool validation = false;         // Khronos validation layer + message sink
  std::optional<KernelVariant> kernels;  // unset = the device's default (kernel_variant.hpp)

  // EPC_DEVICE=N picks the device, EPC_VALIDATION=1 turns validation on, EPC_KERNELS=lanes8 |
  // tiled | generic forces a kernel variant.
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

  VkInstance instance() const { return instance_; }
  VkPhysicalDevice physical_device() const { return physical_; }
  VkDevice device() const { return device_; }
  VkQueue queue() const { return queue_; }
  uint32_t queue_family() const { return queue_family_; }
  const DeviceInfo& info() const { return info_; }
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

  mutable std::mutex messages_mutex_;
  std::vector<std::string> messages_;
  std::string activity_;

  std::unique_ptr<Allocator> allocator_;
  std::unique_ptr<KernelCache> kernels_;
};

}  // namespace epc
