// The three networks, forward and backward, under every kernel variant the device supports:
// the GPU kernels (tiled) and the fallbacks (generic) must compute the same networks as the
// kernels lavapipe runs by default (lanes8), not only the same single ops. The conv2d variants
// block their reductions differently, so agreement is within float rounding, not bitwise.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "engine/ops/elementwise.hpp"
#include "engine/ops/reduce.hpp"
#include "nets/depth_net.hpp"
#include "nets/flow_net.hpp"
#include "nets/init.hpp"
#include "nets/motion_net.hpp"
#include "tests/support/kernel_variants.hpp"
#include "tests/support/op_harness.hpp"
#include "tests/support/test_env.hpp"

namespace epc {
namespace {

using test::HostTensor;

// A network case: declares its parameters in `ps` and returns the forward, which records the
// outputs to compare (the last one a scalar loss) for the given graph inputs.
using Forward = std::function<std::vector<Tensor>(Graph&, const std::vector<Tensor>&)>;
using NetCase = std::function<Forward(ParameterSet&)>;

// Outputs, then the gradient of every parameter, after one run on `inputs` (weights of seed 5).
std::vector<std::vector<float>> run_net(const NetCase& net, const std::vector<HostTensor>& inputs,
                                        std::vector<std::string>& names) {
  Context& c = test::ctx();
  ParameterSet ps(c);
  const Forward forward = net(ps);
  ps.materialize();
  nets::init_parameters(ps, 5);
  Graph g(c);
  g.use_parameters(ps);
  std::vector<Tensor> in;
  for (size_t i = 0; i < inputs.size(); ++i) in.push_back(g.input(inputs[i].shape, "in" + std::to_string(i)));
  std::vector<Tensor> outs = forward(g, in);
  for (const Tensor& o : outs) g.fetch(o);
  g.backward(outs.back());
  names.clear();
  for (size_t i = 0; i < outs.size(); ++i) names.push_back("output " + std::to_string(i));
  for (const Tensor& p : ps.params()) {
    g.fetch(g.grad(p));
    names.push_back("grad " + p.name());
  }
  for (size_t i = 0; i < inputs.size(); ++i) g.set_input(in[i], inputs[i].data);
  g.run();
  std::vector<std::vector<float>> result;
  for (const Tensor& o : outs) result.push_back(g.read(o));
  for (const Tensor& p : ps.params()) result.push_back(g.read(g.grad(p)));
  return result;
}

// Every variant's results against the first supported one's (lanes8 on lavapipe), each tensor
// relative to its largest magnitude.
void expect_variants_agree(const NetCase& net, const std::vector<HostTensor>& inputs, double rtol) {
  const std::vector<KernelVariant> variants = test::kernel_variants();
  if (variants.size() < 2) GTEST_SKIP() << "the device supports one kernel variant only";
  // Batch norm the same way under every variant (lanes8 would take its small-channel kernels,
  // which sum in another order): these nets' deepest batch norms see 2 values a channel, where
  // the input gradient is exactly 0 in theory and rounding noise times 1/std in float, and
  // that noise would reach every gradient upstream. The batch-norm tests cover both kernels.
  setenv("EPC_BN_CHUNKED", "1", 1);
  struct Unset {
    ~Unset() { unsetenv("EPC_BN_CHUNKED"); }
  } unset;
  std::vector<std::string> names;
  std::vector<std::vector<float>> reference;
  for (KernelVariant v : variants) {
    test::ScopedKernelVariant use(v);
    const auto got = run_net(net, inputs, names);
    if (reference.empty()) {
      reference = got;
      continue;
    }
    ASSERT_EQ(got.size(), reference.size());
    for (size_t t = 0; t < got.size(); ++t) {
      const std::string what = names[t] + " under " + kernel_variant_name(v) + " vs " + kernel_variant_name(variants[0]);
      ASSERT_EQ(got[t].size(), reference[t].size()) << what;
      double scale = 0, worst = 0;
      for (float r : reference[t]) scale = std::max(scale, double(std::abs(r)));
      for (size_t i = 0; i < got[t].size(); ++i) {
        ASSERT_TRUE(std::isfinite(got[t][i])) << what << " element " << i;
        worst = std::max(worst, std::abs(double(got[t][i]) - double(reference[t][i])));
      }
      EXPECT_LE(worst, rtol * scale) << what << ": max |diff| " << worst << " of max |ref| " << scale;
    }
  }
}

TEST(NetVariants, DepthNetAgreesUnderEveryKernelVariant) {
  expect_variants_agree(
      [](ParameterSet& ps) -> Forward {
        auto net = std::make_shared<nets::DepthNet>(ps, nets::DepthNetConfig{0.125, 64, 64});
        return [net](Graph& g, const std::vector<Tensor>& in) {
          auto out = net->forward(g, in[0], nets::Mode::Train);
          Tensor loss = ops::add(g, ops::mean(g, ops::square(g, out.depth[0])), ops::mean(g, out.edges[1]));
          return std::vector<Tensor>{out.depth[0], out.depth[3], out.edges[0], loss};
        };
      },
      {test::random_tensor(Shape{2, 3, 64, 64}, 1, 0.f, 1.f)}, 1e-4);
}

TEST(NetVariants, MotionNetAgreesUnderEveryKernelVariant) {
  expect_variants_agree(
      [](ParameterSet& ps) -> Forward {
        auto net = std::make_shared<nets::MotionNet>(ps, nets::MotionNetConfig{0.125, 64, 64, 2});
        return [net](Graph& g, const std::vector<Tensor>& in) {
          auto out = net->forward(g, in[0], {in[1], in[2]}, nets::Mode::Train);
          Tensor loss = ops::add(g, ops::mean(g, ops::square(g, out.pose[1])), ops::mean(g, out.mask[0]));
          return std::vector<Tensor>{out.pose[0], out.pose[1], out.mask[0], loss};
        };
      },
      {test::random_tensor(Shape{2, 3, 64, 64}, 1, 0.f, 1.f), test::random_tensor(Shape{2, 3, 64, 64}, 2, 0.f, 1.f),
       test::random_tensor(Shape{2, 3, 64, 64}, 3, 0.f, 1.f)},
      1e-4);
}

TEST(NetVariants, FlowNetAgreesUnderEveryKernelVariant) {
  // The correlation and the warp between the convolutions: all three variants of the ops.
  expect_variants_agree(
      [](ParameterSet& ps) -> Forward {
        auto net = std::make_shared<nets::FlowNet>(ps, nets::FlowNetConfig{0.125, 64, 64});
        return [net](Graph& g, const std::vector<Tensor>& in) {
          auto out = net->forward(g, in[0], in[1]);
          Tensor loss = ops::add(g, ops::mean(g, ops::square(g, out.full)), ops::mean(g, out.levels[2]));
          return std::vector<Tensor>{out.full, out.levels[0], loss};
        };
      },
      {test::random_tensor(Shape{2, 3, 64, 64}, 4, 0.f, 1.f), test::random_tensor(Shape{2, 3, 64, 64}, 5, 0.f, 1.f)},
      1e-4);
}

}  // namespace
}  // namespace epc
