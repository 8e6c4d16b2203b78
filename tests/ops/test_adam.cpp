// Adam step kernel vs a double-precision CPU Adam, with L2 and decoupled weight decay.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>

#include "engine/ops/elementwise.hpp"
#include "engine/ops/reduce.hpp"
#include "engine/optim.hpp"
#include "engine/kernel.hpp"
#include "tests/support/kernel_variants.hpp"
#include "tests/support/op_harness.hpp"
#include "tests/support/test_env.hpp"

namespace epc {
namespace {

struct CpuAdam {
  AdamOptions o;
  std::vector<double> m, v;
  int t = 0;
  void step(std::vector<double>& w, const std::vector<double>& g) {
    if (m.empty()) { m.assign(w.size(), 0); v.assign(w.size(), 0); }
    ++t;
    for (size_t i = 0; i < w.size(); ++i) {
      double gi = g[i] + (o.decoupled_weight_decay ? 0.0 : o.weight_decay * w[i]);
      m[i] = o.beta1 * m[i] + (1 - o.beta1) * gi;
      v[i] = o.beta2 * v[i] + (1 - o.beta2) * gi * gi;
      const double mh = m[i] / (1 - std::pow(double(o.beta1), t)), vh = v[i] / (1 - std::pow(double(o.beta2), t));
      double upd = mh / (std::sqrt(vh) + o.eps);
      if (o.decoupled_weight_decay) upd += o.weight_decay * w[i];
      w[i] -= o.lr * upd;
    }
  }
};

void check_adam(AdamOptions opt, const char* what) {
  Context& c = test::ctx();
  ParameterSet ps(c);
  Tensor w = ps.add("w", Shape{37});
  Tensor unused = ps.add("unused", Shape{5});  // gets a zero gradient every step
  ps.materialize();
  auto w0 = test::random_tensor(Shape{37}, 61), u0 = test::random_tensor(Shape{5}, 62);
  auto target = test::random_tensor(Shape{37}, 63);
  ps.upload("w", w0.data);
  ps.upload("unused", u0.data);

  Graph g(c);
  g.use_parameters(ps);
  Tensor t = g.input(Shape{37}, "target");
  Tensor loss = ops::sum(g, ops::square(g, ops::sub(g, w, t)));
  g.backward(loss);
  Adam adam(ps, opt);
  adam.record_step(g);
  g.set_input(t, target.data);

  CpuAdam ref{opt};
  std::vector<double> rw = test::to_double(w0.data), ru = test::to_double(u0.data);
  for (int step = 0; step < 6; ++step) {
    g.run();
    std::vector<double> grad(rw.size());
    for (size_t i = 0; i < rw.size(); ++i) grad[i] = 2 * (rw[i] - double(target.data[i]));
    ref.step(rw, grad);
  }
  CpuAdam ref_u{opt};
  for (int step = 0; step < 6; ++step) ref_u.step(ru, std::vector<double>(ru.size(), 0.0));
  EXPECT_EQ(adam.step(), 6u);
  // Six float32 steps of size ~lr; 1e-6 absolute is ~1e-3 of one step.
  test::expect_close(w.download(c), rw, 2e-6, 1e-6, std::string(what) + " w");
  test::expect_close(unused.download(c), ru, 2e-6, 1e-6, std::string(what) + " unused");
}

// Three steps with the gradients read through a texel buffer (lavapipe's default) and through
// a storage buffer give the same bits.
TEST(Adam, TexelAndStorageBufferPathsAgreeBitwise) {
  if (!test::supports_variant(KernelVariant::Lanes8)) GTEST_SKIP() << "no lanes8 on this device";
  test::ScopedKernelVariant lanes8(KernelVariant::Lanes8);
  auto run = [](bool ssbo) {
    if (ssbo) setenv("EPC_TENSOR_IO_SSBO", "1", 1);
    Context& c = test::ctx();
    ParameterSet ps(c);
    Tensor w = ps.add("w", Shape{37});
    ps.materialize();
    ps.upload("w", test::random_tensor(Shape{37}, 64).data);
    Graph g(c);
    g.use_parameters(ps);
    Tensor t = g.input(Shape{37}, "target");
    g.backward(ops::sum(g, ops::square(g, ops::sub(g, w, t))));
    const size_t before = c.kernels().requests("adam_texel");
    Adam adam(ps, AdamOptions{1e-2f, 0.9f, 0.999f, 1e-8f, 0.0f, false});
    adam.record_step(g);
    EXPECT_EQ(c.kernels().requests("adam_texel") > before, !ssbo);
    g.set_input(t, test::random_tensor(Shape{37}, 65).data);
    for (int step = 0; step < 3; ++step) g.run();
    unsetenv("EPC_TENSOR_IO_SSBO");
    return w.download(c);
  };
  const std::vector<float> texel = run(false), ssbo = run(true);
  ASSERT_EQ(texel.size(), ssbo.size());
  EXPECT_EQ(std::memcmp(texel.data(), ssbo.data(), texel.size() * sizeof(float)), 0);
}

TEST(Adam, MatchesCpuReference) { check_adam({1e-2f, 0.9f, 0.999f, 1e-8f, 0.0f, false}, "plain"); }
TEST(Adam, L2WeightDecay) { check_adam({1e-2f, 0.9f, 0.99f, 1e-8f, 0.1f, false}, "L2"); }
TEST(Adam, DecoupledWeightDecay) { check_adam({1e-2f, 0.8f, 0.999f, 1e-6f, 0.1f, true}, "AdamW"); }

TEST(Adam, RejectsBadOptions) {
  ParameterSet ps(test::ctx());
  ps.add("w", Shape{3});
  ps.materialize();
  EXPECT_THROW(Adam(ps, {1e-3f, 1.0f, 0.999f, 1e-8f, 0, false}), Error);
  EXPECT_THROW(Adam(ps, {1e-3f, 0.9f, 0.999f, 0.0f, 0, false}), Error);
  EXPECT_THROW(Adam(ps, {-1.0f, 0.9f, 0.999f, 1e-8f, 0, false}), Error);
}

}  // namespace
}  // namespace epc
