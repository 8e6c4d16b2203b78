// The recorder puts barriers exactly where buffer ranges conflict. Synchronization
// validation (on in the tests) would report any hazard a missing barrier leaves.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>

#include "engine/context.hpp"
#include "engine/error.hpp"
#include "engine/graph.hpp"
#include "engine/kernel.hpp"
#include "engine/memory.hpp"
#include "engine/ops/elementwise.hpp"
#include "tests/support/op_harness.hpp"
#include "tests/support/test_env.hpp"

namespace epc {
namespace {

// Barriers are placed when the recording is finished, once every tensor has its memory.
// Without host-mapped memory the download copy of a fetched tensor reads it: one more.
size_t download_barrier() { return test::ctx().allocator().policy().device_host_mapped ? 0 : 1; }

TEST(Recorder, ReadAfterWriteGetsABarrier) {
  Graph g(test::ctx());
  Tensor a = g.alloc(Shape{64}, "a");
  ops::fill(g, a, 2.0f);
  Tensor b = ops::exp(g, a);  // reads what fill wrote
  g.fetch(b);
  g.finish();
  EXPECT_EQ(g.rec().barrier_count(), 1u + download_barrier());
  g.run();
  EXPECT_FLOAT_EQ(g.read(b)[0], std::exp(2.0f));
}

TEST(Recorder, IndependentDispatchesShareNoBarrier) {
  auto barriers = [](bool read_twice) {
    Graph g(test::ctx());
    Tensor a = g.alloc(Shape{64}, "a"), b = g.alloc(Shape{64}, "b"), c = g.alloc(Shape{64}, "c");
    ops::fill(g, a, 1.0f);
    ops::fill(g, b, 2.0f);
    ops::fill(g, c, 3.0f);
    EXPECT_EQ(g.rec().command_count(), 3u);
    Tensor x, y;
    if (read_twice) {
      x = ops::exp(g, a);  // RAW on a: one barrier
      y = ops::tanh(g, a);  // two readers of the same tensor do not conflict
    }
    g.run();
    return g.rec().barrier_count();
  };
  EXPECT_EQ(barriers(false), 0u);
  EXPECT_EQ(barriers(true), 1u);
}

TEST(Recorder, WriteAfterReadAndWriteAfterWriteGetBarriers) {
  auto barriers = [](int commands) {
    Graph g(test::ctx());
    Tensor a = g.alloc(Shape{64}, "a"), b = g.alloc(Shape{64}, "b"), y;
    ops::fill(g, b, 0.5f);
    ops::fill(g, a, 1.0f);
    if (commands > 0) ops::fill(g, a, 2.0f);  // WAW
    if (commands > 1) y = ops::exp(g, b);      // RAW on b: its fill is still pending
    if (commands > 2) ops::fill(g, b, 0.0f);   // WAR on b
    g.run();
    return g.rec().barrier_count();
  };
  EXPECT_EQ(barriers(0), 0u);
  EXPECT_EQ(barriers(1), 1u);
  EXPECT_EQ(barriers(2), 1u);  // the WAW's barrier came before and ordered b's fill too
  EXPECT_EQ(barriers(3), 2u);
}

TEST(Recorder, DisjointViewsOfOneBufferAreIndependent) {
  auto barriers = [](bool whole) {
    Graph g(test::ctx());
    Tensor base = g.alloc(Shape{128}, "base");
    Tensor lo = Tensor::view(base, 0, Shape{64}, "lo"), hi = Tensor::view(base, 64, Shape{64}, "hi");
    ops::fill(g, lo, 1.0f);
    ops::fill(g, hi, 2.0f);
    if (whole) ops::fill(g, base, 3.0f);  // overlaps both
    g.fetch(base);
    g.run();
    EXPECT_EQ(g.read(base)[100], whole ? 3.0f : 2.0f);
    EXPECT_EQ(lo.buffer(), hi.buffer());
    return g.rec().barrier_count() - download_barrier();
  };
  EXPECT_EQ(barriers(false), 0u);
  EXPECT_EQ(barriers(true), 1u);
}

TEST(Recorder, FinishedRecordingsRejectNewWork) {
  Graph g(test::ctx());
  Tensor a = g.alloc(Shape{8}, "a");
  ops::fill(g, a, 1.0f);
  g.run();
  EXPECT_THROW(ops::fill(g, a, 2.0f), Error);
  g.run();  // and still replays
}


// Texel-buffer bindings (shaders/grid_sample_probe.comp): the same tensor bound as a storage
// buffer, an R32F and an RGBA32F uniform texel buffer; written through a storage buffer and
// through an RGBA32F storage texel buffer (imageStore). Copies through either give the input
// back exactly, with validation on.
TEST(Recorder, TexelBufferBindingsReadAndWriteTensors) {
  const int64_t n = 4096;
  std::vector<float> x(n);
  for (int64_t i = 0; i < n; ++i) x[size_t(i)] = 0.25f * float(i) - 7.0f;
  for (uint32_t mode : {1u, 6u}) {
    Graph g(test::ctx());
    Tensor in = g.input(Shape{n}, "in");
    Tensor y = g.alloc(Shape{n}, "y"), z = g.alloc(Shape{n}, "z");
    ops::fill(g, y, 0.0f);
    ops::fill(g, z, 0.0f);
    const Kernel& k = test::ctx().kernels().get("grid_sample_probe", 5, {mode}, 0b00110, 0b10000);
    EXPECT_EQ(k.texel_bindings, 0b00110u);
    EXPECT_EQ(k.image_bindings, 0b10000u);
    const uint32_t count = uint32_t(n);
    g.rec().dispatch("probe", k,
                     {{in, Access::Read}, {in, Access::Read, TexelFormat::R32F}, {in, Access::Read, TexelFormat::RGBA32F},
                      {y, Access::Write}, {z, Access::Write, TexelFormat::RGBA32F}},
                     count, {uint32_t(n / 16 / 64), 1, 1});
    g.fetch(y);
    g.fetch(z);
    g.set_input(in, x);
    g.run();
    EXPECT_EQ(mode == 1u ? g.read(y) : g.read(z), x) << "mode " << mode;
  }
}

TEST(Recorder, TexelBufferBindingsAreChecked) {
  Graph g(test::ctx());
  Tensor a = g.alloc(Shape{1024}, "a"), y = g.alloc(Shape{1024}, "y");
  Tensor odd = Tensor::view(a, 1, Shape{1020}, "odd");  // 4 bytes in: not texel-aligned
  const Kernel& k = test::ctx().kernels().get("grid_sample_probe", 5, {1u}, 0b00110, 0b10000);
  const uint32_t count = 1024;
  const size_t before = g.rec().command_count();
  auto try_bind = [&](Binding b1, Binding b2, Binding b4) {
    g.rec().dispatch("probe", k, {{a, Access::Read}, b1, b2, {y, Access::Write}, b4}, count, {1, 1, 1});
  };
  const Binding r32{a, Access::Read, TexelFormat::R32F}, rgba{a, Access::Read, TexelFormat::RGBA32F};
  const Binding out{y, Access::Write, TexelFormat::RGBA32F};
  EXPECT_THROW(try_bind({a, Access::Read}, rgba, out), Error);                     // texel binding without format
  EXPECT_THROW(try_bind(r32, rgba, {y, Access::Write}), Error);                    // storage texel without format
  EXPECT_THROW(try_bind({a, Access::ReadWrite, TexelFormat::R32F}, rgba, out), Error);  // uniform texel written
  EXPECT_THROW(try_bind(r32, {odd, Access::Read, TexelFormat::RGBA32F}, out), Error);   // misaligned view
  EXPECT_THROW(g.rec().dispatch("probe", k,
                                {{a, Access::Read, TexelFormat::R32F}, r32, rgba, {y, Access::Write}, out}, count,
                                {1, 1, 1}),
               Error);  // storage buffer given a texel format
  EXPECT_EQ(g.rec().command_count(), before);
  EXPECT_FALSE(g.rec().poisoned());
  EXPECT_THROW(test::ctx().kernels().get("grid_sample_probe", 5, {1u}, 0b100000), Error);  // beyond the bindings
  EXPECT_THROW(test::ctx().kernels().get("grid_sample_probe", 5, {1u}, 0b1, 0b1), Error);  // both kinds

  // texel_buffer_fits: alignment, whole texels, the element limit (and its test override).
  EXPECT_TRUE(texel_buffer_fits(test::ctx(), a, TexelFormat::RGBA32F));
  EXPECT_FALSE(texel_buffer_fits(test::ctx(), odd, TexelFormat::R32F));
  EXPECT_FALSE(texel_buffer_fits(test::ctx(), Tensor::view(a, 0, Shape{6}, "six"), TexelFormat::RGBA32F));
  EXPECT_TRUE(texel_buffer_fits(test::ctx(), Tensor::view(a, 0, Shape{6}, "six"), TexelFormat::R32F));
  EXPECT_FALSE(texel_buffer_fits(test::ctx(), a, TexelFormat::None));
  setenv("EPC_MAX_TEXEL_ELEMENTS", "256", 1);
  EXPECT_TRUE(texel_buffer_fits(test::ctx(), a, TexelFormat::RGBA32F));   // 256 texels
  EXPECT_FALSE(texel_buffer_fits(test::ctx(), a, TexelFormat::R32F));     // 1024 texels
  unsetenv("EPC_MAX_TEXEL_ELEMENTS");
  EXPECT_GE(test::ctx().limits().maxTexelBufferElements, 65536u);
}

// The barriers follow the declared accesses and synchronization validation the shader's
// interface, which counts a binding not declared readonly as written even where a
// specialization constant removes the store. So a writable binding (grid_sample_probe: the
// storage buffer 3 and the storage texel buffer 4) declared Read is refused, unless the
// dispatch declares the same tensor written through another binding.
TEST(Recorder, AWritableBindingDeclaredReadIsRefused) {
  Graph g(test::ctx());
  Tensor a = g.alloc(Shape{1024}, "a"), y = g.alloc(Shape{1024}, "y"), z = g.alloc(Shape{1024}, "z");
  const Kernel& k = test::ctx().kernels().get("grid_sample_probe", 5, {1u}, 0b00110, 0b10000);
  EXPECT_EQ(k.writable_bindings, 0b11000u);  // binding 0 is readonly, 1 and 2 uniform texel buffers
  const Binding r32{a, Access::Read, TexelFormat::R32F}, rgba{a, Access::Read, TexelFormat::RGBA32F};
  const uint32_t count = 1024;
  const size_t before = g.rec().command_count();
  test::expect_error([&] {
    g.rec().dispatch("probe", k, {{a, Access::Read}, r32, rgba, {y, Access::Read}, {z, Access::Write, TexelFormat::RGBA32F}},
                     count, {1, 1, 1});
  }, {"probe", "binding 3", "'y'", "grid_sample_probe", "declared Read", "readonly"});
  test::expect_error([&] {
    g.rec().dispatch("probe", k, {{a, Access::Read}, r32, rgba, {y, Access::Write}, {z, Access::Read, TexelFormat::RGBA32F}},
                     count, {1, 1, 1});
  }, {"binding 4", "'z'", "declared Read"});
  EXPECT_EQ(g.rec().command_count(), before);
  // y written through binding 4 as well: binding 3's read is covered by that write.
  g.rec().dispatch("probe", k, {{a, Access::Read}, r32, rgba, {y, Access::Read}, {y, Access::Write, TexelFormat::RGBA32F}},
                   count, {1, 1, 1});
  EXPECT_EQ(g.rec().command_count(), before + 1);
}

// A dispatch that binds a tensor larger than one storage binding may be (lowered here with
// EPC_MAX_STORAGE_RANGE) is refused with the typed error, naming the op and the tensor; the
// tensor itself is allowed (ops that meet such tensors bind them in slices: conv2d).
TEST(Recorder, BindingATensorOverTheStorageRangeIsATypedErrorNamingOpAndTensor) {
  setenv("EPC_MAX_STORAGE_RANGE", "4096", 1);
  Graph g(test::ctx());
  Tensor big = g.alloc(Shape{2048}, "big_activation");  // 8 KiB
  try {
    const struct { uint32_t n; float value; } push{2048, 1.0f};  // fill.comp's
    g.rec().dispatch("fill", g.ctx().kernels().get("fill", 1), {{big, Access::Write}}, push, {1, 1, 1});
    unsetenv("EPC_MAX_STORAGE_RANGE");
    FAIL() << "an 8 KiB binding passed a 4 KiB limit";
  } catch (const BindingRangeError& e) {
    unsetenv("EPC_MAX_STORAGE_RANGE");
    for (const char* part : {"fill", "big_activation", "maxStorageBufferRange", "4.00 KiB"})
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << part << " in: " << e.what();
  }
  EXPECT_EQ(max_storage_binding(test::ctx()), test::ctx().limits().maxStorageBufferRange);
}

// ops::fill is a transfer command: it needs no binding (a tensor over one storage binding
// fills whole), keeps the dispatch count, and is ordered after the dispatch that wrote the
// tensor before it and before the one that reads it after.
TEST(Recorder, FillIsAHazardTrackedTransferCommand) {
  setenv("EPC_MAX_STORAGE_RANGE", "4096", 1);
  Graph g(test::ctx());
  Tensor big = g.alloc(Shape{2048}, "big");  // 8 KiB, over the lowered binding limit
  ops::fill(g, big, -2.5f);
  unsetenv("EPC_MAX_STORAGE_RANGE");
  Tensor t = g.alloc(Shape{1000}, "t");
  ops::fill(g, t, 3.0f);
  Tensor u = ops::add(g, t, t);  // reads t: after the fill
  ops::fill(g, t, 0.5f);         // overwrites t: after the add
  Tensor v = ops::add(g, t, u);
  EXPECT_EQ(g.rec().dispatch_count(), 2u);
  for (const Tensor& r : {big, u, v}) g.fetch(r);
  g.run();
  EXPECT_EQ(g.read(big), std::vector<float>(2048, -2.5f));
  EXPECT_EQ(g.read(u), std::vector<float>(1000, 6.0f));
  EXPECT_EQ(g.read(v), std::vector<float>(1000, 6.5f));
}

}  // namespace
}  // namespace epc
