// The memory policy (choose_memory_policy) on synthetic memory-property tables of the device
// classes it distinguishes: no device involved.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <utility>
#include <vector>

#include "engine/error.hpp"
#include "engine/memory.hpp"

namespace epc {
namespace {

constexpr VkDeviceSize MiB = 1ull << 20, GiB = 1ull << 30;
constexpr VkMemoryPropertyFlags DL = VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, HV = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT,
                                HC = VK_MEMORY_PROPERTY_HOST_COHERENT_BIT, CACHED = VK_MEMORY_PROPERTY_HOST_CACHED_BIT;

struct Heap {
  VkDeviceSize size;
  bool device_local;
};
struct Type {
  uint32_t heap;
  VkMemoryPropertyFlags flags;
};

MemoryPolicyInput table(VkPhysicalDeviceType device, const std::vector<Heap>& heaps, const std::vector<Type>& types,
                        MemoryMode mode = MemoryMode::Auto) {
  MemoryPolicyInput in;
  in.device_type = device;
  in.mode = mode;
  in.memory.memoryHeapCount = uint32_t(heaps.size());
  for (size_t i = 0; i < heaps.size(); ++i)
    in.memory.memoryHeaps[i] = {heaps[i].size, heaps[i].device_local ? VkMemoryHeapFlags(VK_MEMORY_HEAP_DEVICE_LOCAL_BIT) : 0u};
  in.memory.memoryTypeCount = uint32_t(types.size());
  for (size_t i = 0; i < types.size(); ++i) in.memory.memoryTypes[i] = {types[i].flags, types[i].heap};
  in.allowed_types = (1u << types.size()) - 1;
  return in;
}

// A discrete GPU without resizable BAR, as NVIDIA drivers list it: 16 GiB of VRAM, system
// memory, and the 256 MiB BAR window as a third heap.
MemoryPolicyInput discrete_no_rebar(MemoryMode mode = MemoryMode::Auto) {
  return table(VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU, {{16 * GiB, true}, {32 * GiB, false}, {256 * MiB, true}},
               {{1, 0}, {0, DL}, {1, HV | HC}, {1, HV | HC | CACHED}, {2, DL | HV | HC}}, mode);
}

// The same GPU with resizable BAR: the host-visible VRAM type lives in the full VRAM heap.
MemoryPolicyInput discrete_rebar() {
  return table(VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU, {{16 * GiB, true}, {32 * GiB, false}},
               {{0, DL}, {1, HV | HC}, {1, HV | HC | CACHED}, {0, DL | HV | HC}});
}

bool contains(const std::vector<uint32_t>& v, uint32_t x) { return std::find(v.begin(), v.end(), x) != v.end(); }

TEST(MemoryPolicy, DiscreteGpuKeepsTensorsOutOfTheBarWindow) {
  const MemoryPolicy p = choose_memory_policy(discrete_no_rebar());
  EXPECT_EQ(p.mode, MemoryMode::Discrete);
  EXPECT_FALSE(p.device_host_mapped);
  EXPECT_FALSE(p.resizable_bar);
  ASSERT_FALSE(p.device_types.empty());
  EXPECT_EQ(p.device_types.front(), 1u);      // the 16 GiB device-local heap
  EXPECT_EQ(p.device_types.back(), 4u);       // the BAR window only as the very last resort
  EXPECT_FALSE(contains(p.device_types, 0u));  // neither device-local nor host-visible
  // Host memory comes before the BAR window in the fallback order.
  EXPECT_LT(std::find(p.device_types.begin(), p.device_types.end(), 2u) - p.device_types.begin(),
            std::find(p.device_types.begin(), p.device_types.end(), 4u) - p.device_types.begin());
  ASSERT_FALSE(p.upload_types.empty());
  ASSERT_FALSE(p.download_types.empty());
  EXPECT_EQ(p.upload_types.front(), 2u);    // uncached system memory: written once by the host
  EXPECT_EQ(p.download_types.front(), 3u);  // HOST_CACHED: read by the host
  EXPECT_NE(p.description.find("discrete (auto)"), std::string::npos) << p.description;
  EXPECT_NE(p.description.find("resizable BAR: no"), std::string::npos) << p.description;
  EXPECT_NE(p.description.find("16.00 GiB device-local"), std::string::npos) << p.description;
}

TEST(MemoryPolicy, ResizableBarMakesHostVisibleVramAdmissible) {
  const MemoryPolicy p = choose_memory_policy(discrete_rebar());
  EXPECT_EQ(p.mode, MemoryMode::Discrete);
  EXPECT_TRUE(p.resizable_bar);
  EXPECT_FALSE(p.device_host_mapped);  // outputs still come back through HOST_CACHED staging
  ASSERT_GE(p.device_types.size(), 2u);
  EXPECT_EQ(p.device_types[0], 0u);
  EXPECT_EQ(p.device_types[1], 3u);  // the same VRAM, host-visible: the next choice
  EXPECT_EQ(p.upload_types.front(), 1u);
  EXPECT_EQ(p.download_types.front(), 2u);
  EXPECT_NE(p.description.find("resizable BAR: yes"), std::string::npos) << p.description;

  // AMD lists the visible VRAM as its own heap, a few MiB short of the whole: still ReBAR.
  MemoryPolicyInput amd = table(VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU,
                                {{16 * GiB, true}, {32 * GiB, false}, {16 * GiB - 32 * MiB, true}},
                                {{0, DL}, {1, HV | HC}, {2, DL | HV | HC}, {1, HV | HC | CACHED}});
  const MemoryPolicy a = choose_memory_policy(amd);
  EXPECT_TRUE(a.resizable_bar);
  EXPECT_EQ(a.device_types[0], 0u);
  EXPECT_EQ(a.device_types[1], 2u);
}

TEST(MemoryPolicy, IntegratedGpuUsesOneHostMappedPool) {
  // Intel-like: all memory is one device-local heap with host-visible types.
  const MemoryPolicy p = choose_memory_policy(table(VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU, {{16 * GiB, true}},
                                                    {{0, DL}, {0, DL | HV | HC}, {0, DL | HV | HC | CACHED}}));
  EXPECT_EQ(p.mode, MemoryMode::Unified);
  EXPECT_TRUE(p.device_host_mapped);
  EXPECT_EQ(p.device_types.front(), 1u);
  EXPECT_FALSE(contains(p.device_types, 0u));  // not host-visible: cannot be mapped
  EXPECT_TRUE(p.upload_types.empty());
  EXPECT_TRUE(p.download_types.empty());
  EXPECT_NE(p.description.find("no staging"), std::string::npos) << p.description;

  // AMD APU-like: a small device-local carve-out, the rest host memory; the carve-out first,
  // host memory the fallback when it is full.
  const MemoryPolicy apu = choose_memory_policy(
      table(VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU, {{512 * MiB, true}, {16 * GiB, false}},
            {{0, DL}, {1, HV | HC}, {0, DL | HV | HC}, {1, HV | HC | CACHED}}));
  EXPECT_TRUE(apu.device_host_mapped);
  ASSERT_EQ(apu.device_types.size(), 3u);
  EXPECT_EQ(apu.device_types[0], 2u);
  EXPECT_TRUE(contains(apu.device_types, 1u) && contains(apu.device_types, 3u));
}

TEST(MemoryPolicy, CpuDeviceLikeLavapipeIsUnified) {
  const MemoryPolicyInput lvp =
      table(VK_PHYSICAL_DEVICE_TYPE_CPU, {{2 * GiB, true}}, {{0, DL | HV | HC | CACHED}});
  const MemoryPolicy p = choose_memory_policy(lvp);
  EXPECT_EQ(p.mode, MemoryMode::Unified);
  EXPECT_TRUE(p.device_host_mapped);
  EXPECT_EQ(p.device_types, std::vector<uint32_t>{0});
}

TEST(MemoryPolicy, ForcedDiscreteEmulatesAGpuOnUnifiedMemory) {
  MemoryPolicyInput lvp = table(VK_PHYSICAL_DEVICE_TYPE_CPU, {{2 * GiB, true}}, {{0, DL | HV | HC | CACHED}},
                                MemoryMode::Discrete);
  const MemoryPolicy p = choose_memory_policy(lvp);
  EXPECT_EQ(p.mode, MemoryMode::Discrete);
  EXPECT_FALSE(p.device_host_mapped);  // the one type is host-visible, but never mapped for tensors
  EXPECT_EQ(p.device_types, std::vector<uint32_t>{0});
  EXPECT_EQ(p.upload_types, std::vector<uint32_t>{0});
  EXPECT_EQ(p.download_types, std::vector<uint32_t>{0});
  EXPECT_NE(p.description.find("discrete (forced)"), std::string::npos) << p.description;

  // On an integrated GPU, forced discrete puts tensors in the type the host cannot map.
  const MemoryPolicy i = choose_memory_policy(table(VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU, {{8 * GiB, true}},
                                                    {{0, DL}, {0, DL | HV | HC}}, MemoryMode::Discrete));
  EXPECT_EQ(i.device_types.front(), 0u);
  EXPECT_FALSE(i.device_host_mapped);
}

TEST(MemoryPolicy, ForcedUnifiedOnADiscreteGpuAvoidsTheBarWindow) {
  const MemoryPolicy p = choose_memory_policy(discrete_no_rebar(MemoryMode::Unified));
  EXPECT_EQ(p.mode, MemoryMode::Unified);
  EXPECT_TRUE(p.device_host_mapped);
  EXPECT_FALSE(contains(p.device_types, 1u));  // VRAM the host cannot map
  EXPECT_EQ(p.device_types.front(), 2u);       // system memory the GPU reaches
  EXPECT_EQ(p.device_types.back(), 4u);        // the 256 MiB window last
  EXPECT_NE(p.description.find("unified (forced)"), std::string::npos) << p.description;
}

TEST(MemoryPolicy, OnlyHostVisibleStorageTypeIsTheLastResort) {
  // A discrete GPU whose buffers of our usage may live only in host memory.
  MemoryPolicyInput in = discrete_no_rebar();
  in.allowed_types = (1u << 2) | (1u << 3);
  const MemoryPolicy p = choose_memory_policy(in);
  EXPECT_EQ(p.mode, MemoryMode::Discrete);
  EXPECT_FALSE(p.device_host_mapped);
  EXPECT_EQ(p.device_types.front(), 2u);
  EXPECT_NE(p.description.find("host memory"), std::string::npos) << p.description;
}

TEST(MemoryPolicy, TypesForOtherUsesAreNeverChosen) {
  // AMD's device-coherent types need a feature the engine does not enable; lazily allocated
  // memory is for transient attachments.
  const MemoryPolicy p = choose_memory_policy(
      table(VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU, {{8 * GiB, true}, {16 * GiB, false}},
            {{0, DL | VK_MEMORY_PROPERTY_DEVICE_COHERENT_BIT_AMD}, {0, DL | VK_MEMORY_PROPERTY_LAZILY_ALLOCATED_BIT},
             {0, DL}, {1, HV | HC}}));
  EXPECT_EQ(p.device_types.front(), 2u);
  EXPECT_FALSE(contains(p.device_types, 0u));
  EXPECT_FALSE(contains(p.device_types, 1u));
}

TEST(MemoryPolicy, NoAdmissibleTypeIsAnErrorListingTheTypes) {
  MemoryPolicyInput in = discrete_no_rebar();
  in.allowed_types = 1u << 0;  // only the flagless type
  try {
    choose_memory_policy(in);
    FAIL() << "a policy without any admissible type";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("no memory type usable for tensors"), std::string::npos) << m;
    EXPECT_NE(m.find("0x1"), std::string::npos) << m;
  }
}

TEST(MemoryPolicy, BudgetsBoundTheUsableMemoryAndShowInTheDescription) {
  MemoryPolicyInput in = discrete_no_rebar();
  EXPECT_EQ(usable_device_memory(in.memory, {}), 16 * GiB);
  in.heap_budgets = {12 * GiB, 30 * GiB, 200 * MiB};
  EXPECT_EQ(usable_device_memory(in.memory, in.heap_budgets), 12 * GiB);
  const MemoryPolicy p = choose_memory_policy(in);
  EXPECT_NE(p.description.find("budget 12.00 GiB"), std::string::npos) << p.description;
  // A budget shrinks no heap's class: the BAR window stays the BAR window.
  EXPECT_EQ(p.device_types.front(), 1u);
  EXPECT_EQ(p.device_types.back(), 4u);
  // Without device-local heaps the largest heap counts.
  const MemoryPolicyInput host = table(VK_PHYSICAL_DEVICE_TYPE_CPU, {{4 * GiB, false}}, {{0, HV | HC}});
  EXPECT_EQ(usable_device_memory(host.memory, {}), 4 * GiB);
}

TEST(MemoryPolicy, ModeNamesParse) {
  EXPECT_EQ(parse_memory_mode("auto"), MemoryMode::Auto);
  EXPECT_EQ(parse_memory_mode("unified"), MemoryMode::Unified);
  EXPECT_EQ(parse_memory_mode("discrete"), MemoryMode::Discrete);
  EXPECT_FALSE(parse_memory_mode("gpu").has_value());
  EXPECT_FALSE(parse_memory_mode("").has_value());
}

}  // namespace
}  // namespace epc
