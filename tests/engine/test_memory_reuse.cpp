// Memory reuse by liveness in recorded graphs: the same bits with and without it, what is kept
// out of the shared arenas (fetched tensors, tensors the host holds, tensors read before they
// are written), views keeping their base alive, and host access to shared memory refused.
// Synchronization validation (on in the tests) reports any barrier the reuse would need and miss.
#include <gtest/gtest.h>

#include <cstdlib>
#include <cmath>
#include <cstring>

#include "engine/context.hpp"
#include "engine/error.hpp"
#include "engine/graph.hpp"
#include "engine/memory.hpp"
#include "engine/ops/concat.hpp"
#include "engine/ops/elementwise.hpp"
#include "engine/ops/pool.hpp"
#include "engine/ops/reduce.hpp"
#include "engine/ops/resize.hpp"
#include "engine/optim.hpp"
#include "tests/support/op_harness.hpp"
#include "tests/support/small_net.hpp"
#include "tests/support/test_env.hpp"

namespace epc {
namespace {

const Shape kInput{2, 3, 16, 20};

// A few steps of a small encoder-decoder (conv, relu, pooling, upsampling, a skip through
// concat, reshape views) with Adam; returns every loss, the input gradient of the last step
// and the trained parameters.
struct Trained {
  std::vector<float> losses, input_grad, params;
  GraphMemory memory;
  size_t barriers = 0;
};

// Records the forward pass; its intermediates' handles end here, so reuse may share them.
Tensor record_loss(Graph& g, const test::SmallNet& enc, const test::SmallNet& dec, const Tensor& x,
                   const Tensor& target) {
  const Tensor e = ops::relu(g, enc.forward(g, x));                      // [2,8,16,20]
  const Tensor low = ops::avg_pool2d(g, e, 2, 2);                        // [2,8,8,10]
  const Tensor up = ops::resize_bilinear(g, ops::relu(g, low), 16, 20);  // [2,8,16,20]
  const Tensor flat = ops::reshape(g, ops::concat_channels(g, {e, up}), Shape{2, 16 * 320});
  const Tensor y = dec.forward(g, ops::reshape(g, flat, Shape{2, 16, 16, 20}));
  return ops::mean(g, ops::square(g, ops::sub(g, y, target)));
}

Trained train(bool reuse) {
  Context& c = test::ctx();
  ParameterSet ps(c);
  test::SmallNet enc(ps, {3, 8, 8}, "enc"), dec(ps, {16, 8, 2}, "dec");
  ps.materialize();
  enc.init(ps, 11);
  dec.init(ps, 12);
  Adam adam(ps, {1e-2f});
  Graph g(c, GraphOptions{.memory_reuse = reuse});
  g.use_parameters(ps);
  Tensor x = g.input(kInput, "x");
  x.set_requires_grad(true);
  Tensor target = g.input(Shape{2, 2, 16, 20}, "target");
  Tensor loss = record_loss(g, enc, dec, x, target);
  g.fetch(loss);
  g.backward(loss);
  Tensor gx = g.grad(x);
  g.fetch(gx);
  adam.record_step(g);
  g.finish();
  Trained out;
  for (uint32_t step = 0; step < 4; ++step) {
    g.set_input(x, test::random_tensor(kInput, 100 + step).data);
    g.set_input(target, test::random_tensor(target.shape(), 200 + step).data);
    g.run();
    out.losses.push_back(g.read(loss)[0]);
  }
  out.input_grad = g.read(gx);
  for (const Tensor& p : ps.params()) {
    const auto v = p.download(c);
    out.params.insert(out.params.end(), v.begin(), v.end());
  }
  out.memory = g.memory();
  out.barriers = g.rec().barrier_count();
  return out;
}

bool same_bits(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

TEST(MemoryReuse, TrainingGivesTheSameBitsWithAndWithoutReuse) {
  const Trained off = train(false), on = train(true);
  EXPECT_TRUE(same_bits(on.losses, off.losses));
  EXPECT_TRUE(same_bits(on.input_grad, off.input_grad));
  EXPECT_TRUE(same_bits(on.params, off.params));
  EXPECT_EQ(off.memory.shared_tensors, 0u);
  EXPECT_GT(on.memory.shared_tensors, 10u);
  EXPECT_LT(on.memory.arena_bytes, on.memory.shared_bytes / 2) << "the step's tensors barely shared memory";
  EXPECT_GE(on.memory.arena_bytes, on.memory.peak_live_bytes);
  EXPECT_LE(double(on.memory.arena_bytes), 1.1 * double(on.memory.peak_live_bytes));
  EXPECT_EQ(on.barriers, off.barriers);  // bytes are reused only across barriers that were there anyway
}

TEST(MemoryReuse, PlansAreDeterministic) {
  const Trained a = train(true), b = train(true);
  EXPECT_EQ(a.memory.arena_bytes, b.memory.arena_bytes);
  EXPECT_EQ(a.memory.shared_tensors, b.memory.shared_tensors);
  EXPECT_EQ(a.barriers, b.barriers);
}

TEST(MemoryReuse, TensorsTheHostCanReachKeepTheirMemory) {
  Context& c = test::ctx();
  Graph g(c);
  Tensor x = g.input(Shape{256}, "x");
  Tensor held = ops::exp(g, x);                                 // a handle outside the graph: kept
  Tensor fetched = ops::tanh(g, ops::scale(g, held, -1.0f));    // fetched: kept; the scale shared
  g.fetch(fetched);
  Tensor state = ops::exp(g, g.alloc(Shape{256}, "state"));     // read before written: kept
  Tensor chain = ops::relu(g, ops::exp(g, ops::scale(g, x, -1.0f)));  // shared but the held relu
  g.finish();
  EXPECT_EQ(g.memory().shared_tensors, 3u);
  EXPECT_EQ(g.memory().kept_tensors, 5u);
  std::vector<float> v(256, 0.5f);
  g.set_input(x, v);
  g.run();
  EXPECT_NEAR(g.read(fetched)[7], std::tanh(-std::exp(0.5f)), 1e-6);
  EXPECT_NEAR(held.download(c)[3], std::exp(0.5f), 1e-6);  // its own memory: the host may look
  (void)state;
  (void)chain;
}

// base's two halves are views; the upper one is read last, after a chain of tensors came and
// went: none of them may land in base's bytes although base itself is never bound again.
Tensor record_views(Graph& g, const Tensor& x) {
  const Tensor base = ops::exp(g, x);
  const Tensor lower = Tensor::view(base, 0, Shape{256}, "lower"), upper = Tensor::view(base, 256, Shape{256}, "upper");
  Tensor acc = ops::scale(g, lower, -1.0f);
  for (int i = 0; i < 8; ++i) acc = ops::tanh(g, ops::add(g, acc, ops::scale(g, acc, 0.5f)));
  return ops::add(g, ops::sum(g, acc), ops::sum(g, upper));
}

TEST(MemoryReuse, AViewKeepsItsBaseAlive) {
  std::vector<float> v(512);
  for (size_t i = 0; i < v.size(); ++i) v[i] = 0.01f * float(i) - 2.0f;
  std::vector<float> results;
  for (bool reuse : {true, false}) {
    Graph g(test::ctx(), GraphOptions{.memory_reuse = reuse});
    Tensor x = g.input(Shape{512}, "x");
    Tensor out = record_views(g, x);
    g.fetch(out);
    g.finish();
    EXPECT_EQ(g.memory().shared_tensors > 20u, reuse);
    g.set_input(x, v);
    g.run();
    results.push_back(g.read(out)[0]);
  }
  EXPECT_EQ(std::memcmp(&results[0], &results[1], 4), 0) << results[0] << " vs " << results[1];
}

TEST(MemoryReuse, SharedMemoryIsRefusedToTheHostAndToOtherGraphs) {
  Context& c = test::ctx();
  Graph g(c);
  Tensor x = g.input(Shape{64}, "x");
  x.set_requires_grad(true);
  Tensor loss = ops::sum(g, ops::exp(g, ops::scale(g, x, -1.0f)));
  g.fetch(loss);
  g.backward(loss);
  g.finish();
  Tensor inner = g.grad(loss);  // the seed gradient: nobody fetched it, so it is shared
  ASSERT_TRUE(inner.defined());
  ASSERT_TRUE(inner.impl()->storage->shared());
  test::expect_error([&] { inner.download(c); }, {"download", "reused", "fetch()"});
  test::expect_error([&] { inner.upload(c, std::vector<float>(1)); }, {"upload", "reused"});
  Graph other(c);
  test::expect_error([&] { ops::exp(other, inner); }, {"intermediate of a finished graph"});
}

TEST(MemoryReuse, TheEnvironmentTurnsItOff) {
  setenv("EPC_MEMORY_REUSE", "0", 1);
  EXPECT_FALSE(Graph(test::ctx()).memory_reuse());
  setenv("EPC_MEMORY_REUSE", "yes", 1);
  test::expect_error([] { Graph g(test::ctx()); }, {"EPC_MEMORY_REUSE", "yes"});
  unsetenv("EPC_MEMORY_REUSE");
  EXPECT_TRUE(Graph(test::ctx()).memory_reuse());
  EXPECT_FALSE(Graph(test::ctx(), GraphOptions{.memory_reuse = false}).memory_reuse());
}

}  // namespace
}  // namespace epc
