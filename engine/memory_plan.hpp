#pragma once
// Memory planning by liveness: tensors whose lifetimes (the first to the last command of a
// recorded step that touches them) do not overlap may share bytes. A pure function, so that
// it is tested without a device; Graph::finish applies it (docs/engine.md, "Memory reuse").
#include <cstddef>
#include <cstdint>
#include <vector>

namespace epc {

struct Lifetime {
  uint64_t bytes = 0;
  size_t first = 0, last = 0;  // command indices, inclusive
};

struct Placement {
  size_t arena = 0;
  uint64_t offset = 0;  // bytes into the arena, a multiple of the alignment
};

struct MemoryPlan {
  std::vector<Placement> placements;  // one per lifetime, in the input's order
  std::vector<uint64_t> arena_bytes;  // each arena's size: the end of its last tensor
};

inline bool lifetimes_overlap(const Lifetime& a, const Lifetime& b) { return a.first <= b.last && b.first <= a.last; }

// Greedy by size (Pisarchyk & Lee 2020, TFLite's arena planner): the largest tensor first, each
// into the smallest gap between the tensors already placed whose lifetimes overlap its own, or
// after the last of them, in the first arena where it ends within `arena_capacity` (an arena
// is one buffer; a tensor larger than the capacity gets an arena of its size). The same greedy
// placement also runs in other orders (longest lifetime, largest size times lifetime, first
// use first); the plan with the fewest bytes wins. Sizes are rounded up to `alignment`.
// Deterministic: every order breaks its ties by first use or size, then input order.
MemoryPlan plan_memory(const std::vector<Lifetime>& tensors, uint64_t alignment, uint64_t arena_capacity);

}  // namespace epc
