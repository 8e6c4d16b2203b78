#pragma once
// Helpers shared by the op implementations (not part of the public op API).
#include <algorithm>
#include <array>
#include <cstdlib>
#include <cstdint>
#include <limits>
#include <string>

#include "engine/error.hpp"
#include "engine/tensor.hpp"
#include "shaders/common/workgroup.h"

namespace epc::ops::detail {

constexpr uint32_t kLocal = EPC_LOCAL;  // local size of the shaders' 1-D workgroups
constexpr uint32_t kChunk = EW_CHUNK;   // floats per invocation of element-wise shaders
// Loop iterations one shader invocation may run in all: a quarter of lavapipe's 65,535, after
// which gallivm ends every loop silently (docs/kernels.md, "Loop limit"). Kernels whose loops
// scale with the data size their work (chunks, splits) by it or refuse what would pass it.
constexpr uint32_t kMaxLoopIterations = 16384;
// Terms one invocation adds in sequence where a long sum goes in chunks (binary_bwd's
// broadcast path, mean_spatial): within kMaxLoopIterations also where a chunk is read 4 at a time.
constexpr uint32_t kSerialTerms = kMaxLoopIterations / 2;

inline uint32_t u32(int64_t v, const char* op) {
  if (v < 0 || v > int64_t(std::numeric_limits<uint32_t>::max()))
    throw Error(std::string(op) + ": size " + std::to_string(v) + " does not fit the kernels' 32-bit indices");
  return uint32_t(v);
}

// An A/B or test switch: the environment variable is set, non-empty and not "0".
inline bool env_flag(const char* name) {
  const char* s = std::getenv(name);
  return s && *s && *s != '0';
}

inline uint32_t div_up(int64_t a, int64_t b) { return uint32_t((a + b - 1) / b); }

// EPC_PROFILE_SHAPES set: profiler rows carry the op's shapes (conv layers, broadcast gradients).
inline bool profile_shapes() {
  static const bool on = std::getenv("EPC_PROFILE_SHAPES") != nullptr;
  return on;
}

// Workgroups for `invocations` flat invocations of `local` each, wrapped into y past 65535
// groups (shaders index them with flat_invocation()).
inline std::array<uint32_t, 3> grid(int64_t invocations, uint32_t local = kLocal) {
  const int64_t groups = std::max<int64_t>(1, (invocations + local - 1) / local);
  if (groups <= 65535) return {uint32_t(groups), 1, 1};
  return {65535, div_up(groups, 65535), 1};
}

// Workgroups of an element-wise shader over n floats (kChunk per invocation).
inline std::array<uint32_t, 3> ew_grid(int64_t n) { return grid((n + kChunk - 1) / kChunk); }

// Argument checks of the ops here and in hmp/: an Error names the op, then the argument by
// its role ("input", "mask") or name and shape.

// "'name' [2, 3, 4, 5]"
inline std::string describe(const Tensor& t) { return "'" + t.name() + "' " + t.shape().str(); }

inline void require_defined(const char* op, const char* role, const Tensor& t) {
  if (!t.defined()) throw Error(std::string(op) + ": " + role + " is undefined");
}

inline void require_same_shape(const char* op, const Tensor& a, const Tensor& b) {
  if (a.shape() != b.shape()) throw Error(std::string(op) + ": shapes differ: " + describe(a) + " vs " + describe(b));
}

}  // namespace epc::ops::detail
