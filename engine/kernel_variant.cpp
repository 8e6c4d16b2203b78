#include "engine/kernel_variant.hpp"

namespace epc {

const char* kernel_variant_name(KernelVariant v) {
  switch (v) {
    case KernelVariant::Lanes8: return "lanes8";
    case KernelVariant::Tiled: return "tiled";
    case KernelVariant::Generic: return "generic";
  }
  return "?";
}

std::optional<KernelVariant> parse_kernel_variant(std::string_view s) {
  for (KernelVariant v : {KernelVariant::Lanes8, KernelVariant::Tiled, KernelVariant::Generic})
    if (s == kernel_variant_name(v)) return v;
  return std::nullopt;
}

SubgroupInfo query_subgroups(VkPhysicalDevice pd) {
  VkPhysicalDeviceSubgroupProperties sub{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_PROPERTIES};
  VkPhysicalDeviceProperties2 p2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
  p2.pNext = &sub;
  vkGetPhysicalDeviceProperties2(pd, &p2);
  SubgroupInfo s;
  s.size = sub.subgroupSize;
  s.compute = (sub.supportedStages & VK_SHADER_STAGE_COMPUTE_BIT) != 0;
  s.basic = s.compute && (sub.supportedOperations & VK_SUBGROUP_FEATURE_BASIC_BIT);
  s.shuffle = s.compute && (sub.supportedOperations & VK_SUBGROUP_FEATURE_SHUFFLE_BIT);
  s.arithmetic = s.compute && (sub.supportedOperations & VK_SUBGROUP_FEATURE_ARITHMETIC_BIT);
  return s;
}

std::string kernel_variant_unsupported(const SubgroupInfo& s, KernelVariant v) {
  if (v != KernelVariant::Lanes8) return {};
  if (!s.basic || !s.shuffle) return "lanes8 needs subgroup basic and shuffle operations in compute shaders";
  if (s.size != 8) return "lanes8 needs 8-lane subgroups, the device's are " + std::to_string(s.size) + " lanes wide";
  return {};
}

std::vector<KernelVariant> supported_kernel_variants(const SubgroupInfo& s) {
  std::vector<KernelVariant> out;
  for (KernelVariant v : {KernelVariant::Lanes8, KernelVariant::Tiled, KernelVariant::Generic})
    if (kernel_variant_unsupported(s, v).empty()) out.push_back(v);
  return out;
}

KernelVariant default_kernel_variant(const SubgroupInfo& s) {
  return kernel_variant_unsupported(s, KernelVariant::Lanes8).empty() ? KernelVariant::Lanes8 : KernelVariant::Tiled;
}

}  // namespace epc
