#pragma once
// Runs a block of a test under each kernel variant the device supports (kernel_variant.hpp):
//   for (KernelVariant v : test::kernel_variants()) { test::ScopedKernelVariant use(v); ... }
// Graphs recorded inside the scope use variant v; the previous one is restored afterwards.
#include <string>
#include <vector>

#include "engine/context.hpp"
#include "tests/support/test_env.hpp"

namespace epc::test {

inline std::vector<KernelVariant> kernel_variants() { return ctx().supported_kernel_variants(); }
inline bool supports_variant(KernelVariant v) {
  for (KernelVariant k : kernel_variants())
    if (k == v) return true;
  return false;
}

class ScopedKernelVariant {
 public:
  explicit ScopedKernelVariant(KernelVariant v) : saved_(ctx().kernel_variant()) { ctx().set_kernel_variant(v); }
  ~ScopedKernelVariant() { ctx().set_kernel_variant(saved_); }
  ScopedKernelVariant(const ScopedKernelVariant&) = delete;
  ScopedKernelVariant& operator=(const ScopedKernelVariant&) = delete;

 private:
  KernelVariant saved_;
};

inline std::string variant_tag(KernelVariant v) { return std::string(" [") + kernel_variant_name(v) + "]"; }

}  // namespace epc::test
