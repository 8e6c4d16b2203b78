// The liveness planner (engine/memory_plan.hpp) as a pure function: tensors that are live at
// the same command never share a byte, placements are aligned and inside their arena, arenas
// respect the capacity, and the plan is deterministic and close to the peak of live bytes.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "engine/error.hpp"
#include "engine/memory_plan.hpp"

namespace epc {
namespace {

uint64_t aligned(uint64_t v, uint64_t a) { return (v + a - 1) / a * a; }

void expect_valid(const std::vector<Lifetime>& t, const MemoryPlan& plan, uint64_t alignment, uint64_t capacity) {
  ASSERT_EQ(plan.placements.size(), t.size());
  uint64_t largest = 0;
  for (size_t i = 0; i < t.size(); ++i) {
    const Placement& p = plan.placements[i];
    ASSERT_LT(p.arena, plan.arena_bytes.size()) << i;
    EXPECT_EQ(p.offset % alignment, 0u) << i;
    EXPECT_LE(p.offset + aligned(t[i].bytes, alignment), plan.arena_bytes[p.arena]) << i;
    largest = std::max(largest, aligned(t[i].bytes, alignment));
  }
  for (uint64_t bytes : plan.arena_bytes) EXPECT_LE(bytes, std::max(capacity, largest));
  for (size_t i = 0; i < t.size(); ++i)
    for (size_t j = i + 1; j < t.size(); ++j) {
      const Placement &a = plan.placements[i], &b = plan.placements[j];
      if (!lifetimes_overlap(t[i], t[j]) || a.arena != b.arena) continue;
      const bool disjoint = a.offset + aligned(t[i].bytes, alignment) <= b.offset ||
                            b.offset + aligned(t[j].bytes, alignment) <= a.offset;
      ASSERT_TRUE(disjoint) << "tensors " << i << " and " << j << " are live together and share bytes";
    }
}

// The most bytes live at one command: no plan can use less memory.
uint64_t peak_live(const std::vector<Lifetime>& t, uint64_t alignment) {
  size_t end = 0;
  for (const Lifetime& l : t) end = std::max(end, l.last + 1);
  uint64_t peak = 0;
  for (size_t c = 0; c < end; ++c) {
    uint64_t live = 0;
    for (const Lifetime& l : t)
      if (l.first <= c && c <= l.last) live += aligned(l.bytes, alignment);
    peak = std::max(peak, live);
  }
  return peak;
}

std::vector<Lifetime> random_lifetimes(uint32_t seed, size_t n, size_t commands, uint64_t max_bytes) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<size_t> at(0, commands - 1), span(0, commands / 8);
  std::uniform_int_distribution<uint64_t> bytes(1, max_bytes);
  std::vector<Lifetime> t(n);
  for (Lifetime& l : t) {
    l.first = at(rng);
    l.last = std::min(commands - 1, l.first + span(rng));
    l.bytes = bytes(rng);
  }
  return t;
}

TEST(MemoryPlan, AChainReusesTheMemoryOfDeadTensors) {
  // a -> b -> c -> d, each read by the next command: a and c, b and d can share.
  const std::vector<Lifetime> t{{1000, 0, 1}, {1000, 1, 2}, {1000, 2, 3}, {1000, 3, 4}};
  const MemoryPlan plan = plan_memory(t, 256, 1 << 20);
  expect_valid(t, plan, 256, 1 << 20);
  ASSERT_EQ(plan.arena_bytes.size(), 1u);
  EXPECT_EQ(plan.arena_bytes[0], 2 * aligned(1000, 256));
  EXPECT_EQ(plan.placements[0].offset, plan.placements[2].offset);
  EXPECT_EQ(plan.placements[1].offset, plan.placements[3].offset);
}

TEST(MemoryPlan, TensorsLiveAtTheSameCommandNeverShare) {
  // The last use of one and the first of the other in one command (an op reading a, writing b)
  // is an overlap: the command needs both.
  const std::vector<Lifetime> t{{64, 0, 3}, {64, 3, 5}};
  const MemoryPlan plan = plan_memory(t, 16, 1 << 20);
  expect_valid(t, plan, 16, 1 << 20);
  EXPECT_EQ(plan.arena_bytes[0], 128u);
}

TEST(MemoryPlan, SmallTensorsFillTheGapsOfLargeOnes) {
  // Big ones at [0,2] and [4,6] share; the small one, live across both, cannot go inside them,
  // the two small ones in [3,3] fit where the big ones are dead.
  const std::vector<Lifetime> t{{4096, 0, 2}, {4096, 4, 6}, {512, 0, 6}, {1024, 3, 3}, {2048, 3, 3}};
  const MemoryPlan plan = plan_memory(t, 256, 1 << 20);
  expect_valid(t, plan, 256, 1 << 20);
  EXPECT_EQ(plan.arena_bytes[0], 4096u + 512u);
}

TEST(MemoryPlan, AnotherOrderWinsWhereGreedyBySizeFragments) {
  // By size: the 48 first at 0, d after it at 48, a into the hole at 0, c at 80: 112 bytes.
  // Longest lifetime first: d, a, c side by side (the peak of live bytes, at command 3), the
  // 48 after d: 96.
  const std::vector<Lifetime> t{{32, 3, 4}, {48, 1, 1}, {32, 3, 4}, {32, 0, 3}};
  const MemoryPlan plan = plan_memory(t, 16, 1 << 20);
  expect_valid(t, plan, 16, 1 << 20);
  EXPECT_EQ(plan.arena_bytes[0], 96u);
  EXPECT_EQ(peak_live(t, 16), 96u);
}

TEST(MemoryPlan, RandomLifetimesArePlacedSafelyNearThePeak) {
  for (uint32_t seed = 1; seed <= 20; ++seed) {
    const auto t = random_lifetimes(seed, 300, 400, 1 << 16);
    const MemoryPlan plan = plan_memory(t, 64, uint64_t(1) << 40);
    expect_valid(t, plan, 64, uint64_t(1) << 40);
    ASSERT_EQ(plan.arena_bytes.size(), 1u);
    const uint64_t peak = peak_live(t, 64);
    EXPECT_GE(plan.arena_bytes[0], peak);
    // Greedy by size stays within a few percent of the bound on such inputs; 1.25 leaves room.
    EXPECT_LE(double(plan.arena_bytes[0]), 1.25 * double(peak)) << "seed " << seed;
  }
}

TEST(MemoryPlan, ArenasRespectTheCapacity) {
  const auto t = random_lifetimes(7, 200, 100, 1 << 16);
  const uint64_t capacity = 1 << 18;
  const MemoryPlan plan = plan_memory(t, 64, capacity);
  expect_valid(t, plan, 64, capacity);
  EXPECT_GT(plan.arena_bytes.size(), 1u);
  // A tensor over the capacity gets an arena of its size; what is live with it goes elsewhere.
  const std::vector<Lifetime> big{{5000, 0, 1}, {100, 0, 1}, {100, 2, 3}};
  const MemoryPlan p2 = plan_memory(big, 16, 1024);
  expect_valid(big, p2, 16, 1024);
  EXPECT_EQ(p2.arena_bytes, (std::vector<uint64_t>{aligned(5000, 16), aligned(100, 16)}));
  EXPECT_EQ(p2.placements[2].arena, 0u);  // dead by then: inside the big one's bytes
}

TEST(MemoryPlan, IsDeterministic) {
  const auto t = random_lifetimes(3, 500, 300, 1 << 20);
  const MemoryPlan a = plan_memory(t, 256, 1 << 24), b = plan_memory(t, 256, 1 << 24);
  EXPECT_EQ(a.arena_bytes, b.arena_bytes);
  for (size_t i = 0; i < t.size(); ++i) {
    EXPECT_EQ(a.placements[i].arena, b.placements[i].arena);
    EXPECT_EQ(a.placements[i].offset, b.placements[i].offset);
  }
}

TEST(MemoryPlan, RejectsBadInput) {
  EXPECT_THROW(plan_memory({{16, 3, 2}}, 16, 1024), Error);
  EXPECT_THROW(plan_memory({{16, 0, 1}}, 0, 1024), Error);
  EXPECT_TRUE(plan_memory({}, 16, 1024).arena_bytes.empty());
}

}  // namespace
}  // namespace epc
