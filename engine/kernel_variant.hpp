#pragma once
// Which family of kernels the heavy ops (conv2d and conv_transpose2d, correlation, the warp's
// sampling and gradients) record on a device. The choice lives here and nowhere else; ops ask
// Context::kernel_variant() when they record.
//
//   lanes8   register-blocked kernels built on 8-lane subgroups and constant-index shuffles:
//            one invocation owns a run of outputs, loads are shared through shuffles. Tuned
//            for lavapipe, whose SIMD width is 8 and whose buffer loads are per-lane loops.
//            Needs subgroupSize == 8 with basic and shuffle operations in compute.
//   tiled    shared-memory tiled kernels (implicit GEMM for the convolutions) with no subgroup
//            operation at all, so correct for any subgroup size; the choice for GPUs.
//   generic  one output per invocation, every legal shape: the correctness fallback.
//
// Default: lanes8 where the device has 8-lane subgroups, else tiled. EPC_KERNELS=lanes8 |
// tiled | generic forces one (tests run every variant the device supports; a variant the
// device cannot run is an error naming the device and what it lacks).
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <vulkan/vulkan.h>

namespace epc {

enum class KernelVariant { Lanes8, Tiled, Generic };

const char* kernel_variant_name(KernelVariant v);
std::optional<KernelVariant> parse_kernel_variant(std::string_view s);

// The subgroup facts the choice depends on (VkPhysicalDeviceSubgroupProperties).
struct SubgroupInfo {
  uint32_t size = 0;
  bool compute = false;  // subgroup operations supported in compute shaders
  bool basic = false, shuffle = false, arithmetic = false;
};

SubgroupInfo query_subgroups(VkPhysicalDevice pd);

// Empty when the device runs `v`, else why not ("subgroup size is 32, lanes8 needs 8").
std::string kernel_variant_unsupported(const SubgroupInfo& s, KernelVariant v);
std::vector<KernelVariant> supported_kernel_variants(const SubgroupInfo& s);
KernelVariant default_kernel_variant(const SubgroupInfo& s);

}  // namespace epc
