// Sub-allocation: alignment, reuse, limits and statistics; the memory policy on this device
// (the discrete rerun of this suite sets EPC_MEMORY=discrete), staging and out-of-memory errors.
#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <string>

#include "engine/context.hpp"
#include "engine/error.hpp"
#include "engine/graph.hpp"
#include "engine/memory.hpp"
#include "engine/ops/elementwise.hpp"
#include "engine/tensor.hpp"
#include "tests/support/test_env.hpp"

namespace epc {
namespace {

TEST(Memory, SubAllocationsAreAlignedAndShareBlocks) {
  Context& c = test::ctx();
  const VkDeviceSize align = c.limits().minStorageBufferOffsetAlignment;
  Tensor a = Tensor::empty(c, Shape{3}, "a");
  Tensor b = Tensor::empty(c, Shape{5, 7}, "b");
  Tensor d = Tensor::empty(c, Shape{1}, "d");
  for (const Tensor* t : {&a, &b, &d}) EXPECT_EQ(t->offset() % align, 0u) << t->name();
  EXPECT_EQ(a.buffer(), b.buffer());  // one block holds them all
  EXPECT_NE(a.offset(), b.offset());
}

TEST(Memory, FreedRangesAreReused) {
  Context& c = test::ctx();
  const auto before = c.allocator().stats();
  VkDeviceSize off;
  {
    Tensor t = Tensor::empty(c, Shape{1000}, "t");
    off = t.offset();
    EXPECT_GE(c.allocator().stats().in_use, before.in_use + 4000);
  }
  EXPECT_EQ(c.allocator().stats().in_use, before.in_use);
  Tensor again = Tensor::empty(c, Shape{1000}, "again");
  EXPECT_EQ(again.offset(), off);
}

TEST(Memory, UploadDownloadRoundTrip) {
  Context& c = test::ctx();
  Tensor t = Tensor::empty(c, Shape{2, 3, 5}, "t");
  std::vector<float> v(30);
  for (size_t i = 0; i < v.size(); ++i) v[i] = float(i) * 0.5f - 3;
  t.upload(c, v);
  EXPECT_EQ(t.download(c), v);
  EXPECT_THROW(t.upload(c, std::vector<float>(29)), Error);
}

// Tensors may be larger than one storage binding (ops bind them in slices; a dispatch that binds
// one whole is a BindingRangeError, tests/engine/test_recorder.cpp), but not larger than one
// device allocation; the check comes before any memory is taken.
TEST(Memory, TensorsOverTheLargestAllocationAreRefusedByName) {
  Context& c = test::ctx();
  EXPECT_GE(c.allocator().max_tensor_bytes(), c.allocator().max_arena_bytes());
  const int64_t floats = int64_t(c.allocator().max_tensor_bytes() / 4) + 1;
  try {
    Tensor t = Tensor::empty(c, Shape{floats}, "huge_activation");
    FAIL() << "tensor over the largest allocation accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("huge_activation"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("largest allocation"), std::string::npos) << e.what();
  }
}

TEST(Memory, ZeroSizedTensorsAreRefused) {
  EXPECT_THROW(Tensor::empty(test::ctx(), Shape{4, 0, 3}, "nothing"), Error);
  EXPECT_THROW(Shape({1, 2, 3, 4, 5}), Error);
  EXPECT_THROW(Shape({-1}), Error);
}

TEST(Memory, ViewsStayInsideTheirStorage) {
  Context& c = test::ctx();
  Tensor base = Tensor::empty(c, Shape{64}, "base");
  Tensor v = Tensor::view(base, 16, Shape{4, 8}, "v");
  EXPECT_EQ(v.offset(), base.offset() + 64);
  EXPECT_THROW(Tensor::view(base, 60, Shape{8}, "past_end"), Error);
}


TEST(Memory, PolicyFollowsTheEnvironmentAndMapsTensorsOnlyWhenUnified) {
  Context& c = test::ctx();
  const MemoryPolicy& p = c.allocator().policy();
  const char* env = std::getenv("EPC_MEMORY");
  if (env && std::strcmp(env, "discrete") == 0) {
    EXPECT_EQ(p.mode, MemoryMode::Discrete);
  } else if (env && std::strcmp(env, "unified") == 0) {
    EXPECT_EQ(p.mode, MemoryMode::Unified);
  }
  EXPECT_EQ(p.device_host_mapped, p.mode == MemoryMode::Unified);
  Tensor t = Tensor::empty(c, Shape{16}, "t");
  EXPECT_EQ(t.host_ptr() != nullptr, p.device_host_mapped);
  EXPECT_NE(c.allocator().describe().find(memory_mode_name(p.mode)), std::string::npos) << c.allocator().describe();
  EXPECT_NE(c.allocator().describe().find("heaps"), std::string::npos) << c.allocator().describe();
}

TEST(Memory, DiscretePolicyStagesEveryTransfer) {
  Context& c = test::ctx();
  Allocator a(c, AllocatorOptions{MemoryMode::Discrete, 0});
  EXPECT_FALSE(a.policy().device_host_mapped);
  auto device = a.allocate(1024, MemoryKind::Device, "device");
  auto up = a.allocate(1024, MemoryKind::Upload, "up");
  auto down = a.allocate(1024, MemoryKind::Download, "down");
  EXPECT_EQ(device->mapped(), nullptr);  // the host never maps tensor memory here
  EXPECT_NE(up->mapped(), nullptr);
  EXPECT_NE(down->mapped(), nullptr);
  EXPECT_NE(up->buffer(), down->buffer());  // separate pools
  EXPECT_EQ(a.stats(MemoryKind::Upload).in_use, a.stats(MemoryKind::Download).in_use);

  // Tensor::upload and download go through the staging pools of the context's allocator.
  if (!c.allocator().policy().device_host_mapped) {
    const auto up_before = c.allocator().stats(MemoryKind::Upload).blocks;
    Tensor t = Tensor::empty(c, Shape{8}, "staged");
    t.upload(c, std::vector<float>(8, 2.5f));
    EXPECT_EQ(t.download(c), std::vector<float>(8, 2.5f));
    EXPECT_GE(c.allocator().stats(MemoryKind::Upload).blocks, std::max<size_t>(up_before, 1));
    EXPECT_GE(c.allocator().stats(MemoryKind::Download).blocks, 1u);
  }
}

TEST(Memory, GraphInputsAndOutputsGetTheirCopiesOnlyWithoutMapping) {
  Context& c = test::ctx();
  const bool mapped = c.allocator().policy().device_host_mapped;
  Graph g(c);
  Tensor x = g.input(Shape{4, 4}, "x");
  EXPECT_EQ(g.rec().command_count(), mapped ? 0u : 1u);  // the upload copy
  Tensor y = ops::relu(g, x);
  g.fetch(y);
  g.finish();
  EXPECT_EQ(g.rec().command_count(), mapped ? 1u : 3u);  // relu, then the download copy
  std::vector<float> v(16);
  for (size_t i = 0; i < v.size(); ++i) v[i] = float(i) - 7.5f;
  for (int replay = 0; replay < 2; ++replay) {
    g.set_input(x, v);
    g.run();
    const auto out = g.read(y);
    for (size_t i = 0; i < v.size(); ++i) ASSERT_EQ(out[i], std::max(v[i], 0.0f)) << i;
    for (float& f : v) f = -f;
  }
}

TEST(Memory, ReadOfATensorNotFetchedIsRefusedOnEveryDevice) {
  // Also where tensor memory is host-mapped: code that forgot fetch() would work on a CPU
  // device and fail on the first discrete GPU.
  Context& c = test::ctx();
  Graph g(c);
  Tensor x = g.input(Shape{4}, "x");
  Tensor y = ops::relu(g, x);
  g.set_input(x, std::vector<float>(4, 1.0f));
  g.run();
  try {
    g.read(y);
    FAIL() << "read of a tensor that was not fetched";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("fetch()"), std::string::npos) << e.what();
  }
}

TEST(Memory, BlocksShrinkToTheHeapAndOutOfMemoryNamesTensorAndHeap) {
  // The test hook caps every heap at 8 MiB: the first block shrinks from 64 MiB to what fits,
  // and the tensor that fits nowhere is refused with the heap's numbers.
  Context& c = test::ctx();
  constexpr VkDeviceSize MiB = 1ull << 20;
  Allocator a(c, AllocatorOptions{c.allocator().policy().mode, 8 * MiB});
  auto first = a.allocate(1 * MiB, MemoryKind::Device, "first");
  EXPECT_LE(a.stats().reserved, 8 * MiB);
  EXPECT_GE(a.stats().reserved, 1 * MiB);
  auto second = a.allocate(5 * MiB, MemoryKind::Device, "second");
  EXPECT_LE(a.stats().reserved, 8 * MiB);
  try {
    auto third = a.allocate(5 * MiB, MemoryKind::Device, "third_activation");
    FAIL() << "allocation over the heap limit accepted";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("third_activation"), std::string::npos) << m;
    EXPECT_NE(m.find("5.00 MiB"), std::string::npos) << m;
    EXPECT_NE(m.find("heap 0"), std::string::npos) << m;
    EXPECT_NE(m.find("reserved by EPC-VK"), std::string::npos) << m;
    EXPECT_NE(m.find("test limit 8.00 MiB"), std::string::npos) << m;
  }
  // Freed space is found again.
  second.reset();
  EXPECT_NO_THROW(a.allocate(5 * MiB, MemoryKind::Device, "again"));
}

}  // namespace
}  // namespace epc
