#include "engine/memory_plan.hpp"

#include <algorithm>
#include <functional>
#include <numeric>
#include <optional>
#include <tuple>
#include <utility>

#include "engine/error.hpp"

namespace epc {
namespace {

uint64_t align_up(uint64_t v, uint64_t a) { return (v + a - 1) / a * a; }

// Places the tensors in `order`, each into the smallest gap between the placed tensors whose
// lifetimes overlap its own, or after the last of them, in the first arena where it fits.
MemoryPlan place(const std::vector<Lifetime>& tensors, const std::vector<uint64_t>& size,
                 const std::vector<size_t>& order, uint64_t capacity) {
  MemoryPlan plan;
  plan.placements.resize(tensors.size());
  std::vector<std::vector<size_t>> placed;          // per arena, the tensors in it
  std::vector<std::pair<uint64_t, uint64_t>> busy;  // [offset, end) of the overlapping ones
  for (size_t t : order) {
    std::optional<Placement> where;
    for (size_t a = 0; a < placed.size() && !where; ++a) {
      busy.clear();
      for (size_t p : placed[a])
        if (lifetimes_overlap(tensors[p], tensors[t]))
          busy.push_back({plan.placements[p].offset, plan.placements[p].offset + size[p]});
      std::sort(busy.begin(), busy.end());
      uint64_t end = 0, best_gap = UINT64_MAX, best = 0;
      bool found = false;
      for (const auto& [lo, hi] : busy) {
        if (lo > end && lo - end >= size[t] && lo - end < best_gap) {
          best_gap = lo - end;
          best = end;
          found = true;
        }
        end = std::max(end, hi);
      }
      if (!found && capacity - end >= size[t]) {
        best = end;
        found = true;
      }
      if (found) where = Placement{a, best};
    }
    if (!where) {
      placed.emplace_back();
      where = Placement{placed.size() - 1, 0};
    }
    plan.placements[t] = *where;
    placed[where->arena].push_back(t);
  }
  plan.arena_bytes.assign(placed.size(), 0);
  for (size_t t = 0; t < tensors.size(); ++t) {
    uint64_t& bytes = plan.arena_bytes[plan.placements[t].arena];
    bytes = std::max(bytes, plan.placements[t].offset + size[t]);
  }
  return plan;
}

}  // namespace

MemoryPlan plan_memory(const std::vector<Lifetime>& tensors, uint64_t alignment, uint64_t arena_capacity) {
  if (alignment == 0) throw Error("plan_memory: alignment must be positive");
  std::vector<uint64_t> size(tensors.size());
  uint64_t largest = 0;
  for (size_t i = 0; i < tensors.size(); ++i) {
    if (tensors[i].first > tensors[i].last) throw Error("plan_memory: a lifetime ends before it starts");
    size[i] = align_up(std::max<uint64_t>(tensors[i].bytes, 1), alignment);
    largest = std::max(largest, size[i]);
  }
  const uint64_t capacity = std::max(arena_capacity, largest);

  // Greedy orders: by size (greedy by size), lifetime (ties by first use, or by size), size
  // times lifetime, first use (ties by size); then input order. The networks' plans come
  // closest to the peak of live bytes under different ones (and tie-breaks matter), so all are
  // tried and the smallest kept.
  auto length = [&](size_t i) { return uint64_t(tensors[i].last - tensors[i].first + 1); };
  using Key = std::function<std::tuple<uint64_t, uint64_t, uint64_t>(size_t)>;  // sorted ascending
  const uint64_t far = UINT64_MAX;
  const std::vector<Key> keys = {
      [&](size_t i) { return std::make_tuple(far - size[i], uint64_t(tensors[i].first), uint64_t(0)); },
      [&](size_t i) { return std::make_tuple(far - length(i), uint64_t(tensors[i].first), uint64_t(0)); },
      [&](size_t i) { return std::make_tuple(far - length(i), far - size[i], uint64_t(tensors[i].first)); },
      [&](size_t i) { return std::make_tuple(far - size[i] * length(i), uint64_t(tensors[i].first), uint64_t(0)); },
      [&](size_t i) { return std::make_tuple(uint64_t(tensors[i].first), far - size[i], uint64_t(0)); }};
  MemoryPlan best;
  uint64_t best_bytes = UINT64_MAX;
  for (const auto& key : keys) {
    std::vector<size_t> order(tensors.size());
    std::iota(order.begin(), order.end(), size_t(0));
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return key(a) < key(b); });
    MemoryPlan plan = place(tensors, size, order, capacity);
    const uint64_t bytes = std::accumulate(plan.arena_bytes.begin(), plan.arena_bytes.end(), uint64_t(0));
    if (bytes < best_bytes) {
      best_bytes = bytes;
      best = std::move(plan);
    }
  }
  return best;
}

}  // namespace epc
