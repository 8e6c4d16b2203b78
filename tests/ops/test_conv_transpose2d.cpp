// conv_transpose2d vs its scatter-form CPU reference, gradients vs finite differences, under
// every kernel variant the device supports (it runs on the conv2d passes: forward = conv2d
// backward-data, input gradient = conv2d forward, weight gradient = conv2d backward-weight).
#include <gtest/gtest.h>

#include <iterator>

#include "engine/kernel.hpp"
#include "engine/ops/conv_transpose2d.hpp"
#include "engine/ops/elementwise.hpp"
#include "engine/ops/reduce.hpp"
#include "tests/reference/conv_transpose2d_ref.hpp"
#include "tests/support/kernel_variants.hpp"
#include "tests/support/op_harness.hpp"
#include "tests/support/test_env.hpp"

namespace epc {
namespace {

using test::HostTensor;
using test::kernel_variants;
using test::ScopedKernelVariant;
using test::variant_tag;

struct Case {
  Shape x, w;
  int s, p, op, d;
  bool bias;
};

// The decoders' k4 s2 p1, odd sizes, output padding, dilation, 1x1 and 3x3 kernels.
const Case kCases[] = {
    {Shape{2, 3, 5, 4}, Shape{3, 2, 4, 4}, 2, 1, 0, 1, true},  {Shape{1, 4, 3, 7}, Shape{4, 5, 3, 3}, 2, 1, 1, 1, false},
    {Shape{2, 2, 6, 5}, Shape{2, 3, 3, 3}, 1, 1, 0, 1, true},  {Shape{1, 3, 4, 4}, Shape{3, 2, 3, 2}, 1, 0, 0, 2, true},
    {Shape{3, 5, 2, 3}, Shape{5, 4, 1, 1}, 1, 0, 0, 1, false}, {Shape{1, 9, 8, 10}, Shape{9, 8, 4, 4}, 2, 1, 0, 1, true},
    // A decoder upconvolution with channel tails in every GEMM dimension of the tiled kernels.
    {Shape{1, 37, 5, 6}, Shape{37, 19, 4, 4}, 2, 1, 0, 1, true}};

std::vector<double> reference(const Case& c, const std::vector<std::vector<double>>& in) {
  return ref::conv_transpose2d<double>(in[0], c.x[0], c.x[1], c.x[2], c.x[3], in[1], c.w[1], c.w[2], c.w[3],
                                       c.bias ? &in[2] : nullptr, c.s, c.p, c.op, c.d);
}

test::DeviceOp device(const Case& c) {
  return [c](Graph& g, const std::vector<Tensor>& in) {
    return ops::conv_transpose2d(g, in[0], in[1], c.bias ? in[2] : Tensor(),
                                 ops::ConvTranspose2dParams::square(c.s, c.p, c.op, c.d));
  };
}

std::vector<HostTensor> inputs(const Case& c, uint32_t seed) {
  std::vector<HostTensor> in{test::random_tensor(c.x, seed), test::random_tensor(c.w, seed + 1)};
  if (c.bias) in.push_back(test::random_tensor(Shape{c.w[1]}, seed + 2));
  return in;
}

TEST(ConvTranspose2d, ForwardMatchesReference) {
  for (const Case& c : kCases) {
    auto in = inputs(c, 200);
    std::vector<std::vector<double>> d;
    for (auto& t : in) d.push_back(test::to_double(t.data));
    const auto want = reference(c, d);
    for (KernelVariant v : kernel_variants()) {
      ScopedKernelVariant use(v);
      auto r = test::run_op(in, device(c));
      // Sums of up to 37*4 products of values in [-1, 1]: 1e-5 absolute.
      test::expect_close(r.output, want, 1e-5, 1e-5, "x " + c.x.str() + " w " + c.w.str() + variant_tag(v));
      EXPECT_EQ(r.shape, ops::conv_transpose2d_output_shape(c.x, c.w, ops::ConvTranspose2dParams::square(c.s, c.p, c.op, c.d)));
    }
  }
}

TEST(ConvTranspose2d, GradientsMatchFiniteDifferences) {
  for (const Case& c : kCases) {
    if (c.x.numel() > 200) continue;  // finite differences are O(n^2): small cases only
    auto in = inputs(c, 300);
    auto ys = ops::conv_transpose2d_output_shape(c.x, c.w, ops::ConvTranspose2dParams::square(c.s, c.p, c.op, c.d));
    HostTensor dy = test::random_tensor(ys, 310);
    auto ref_fn = [&](const std::vector<std::vector<double>>& x) { return reference(c, x); };
    std::vector<std::vector<double>> fd;
    for (size_t i = 0; i < in.size(); ++i) fd.push_back(test::finite_difference(ref_fn, in, i, dy.data));
    for (KernelVariant v : kernel_variants()) {
      ScopedKernelVariant use(v);
      auto r = test::run_op(in, device(c), &dy.data);
      for (size_t i = 0; i < in.size(); ++i)
        test::expect_close(r.grads[i], fd[i], 2e-5, 1e-4,
                           "grad " + std::to_string(i) + " x " + c.x.str() + " w " + c.w.str() + variant_tag(v));
    }
  }
}

TEST(ConvTranspose2d, InputFeedingTwoLayersAccumulates) {
  const Shape xs{1, 2, 3, 3}, ws{2, 2, 4, 4};
  HostTensor x = test::random_tensor(xs, 320), w = test::random_tensor(ws, 321);
  HostTensor dy = test::random_tensor(Shape{1, 2, 6, 6}, 322);
  auto p = ops::ConvTranspose2dParams::square(2, 1);
  auto ref_fn = [&](const std::vector<std::vector<double>>& v) {
    auto y = ref::conv_transpose2d<double>(v[0], 1, 2, 3, 3, v[1], 2, 4, 4, nullptr, 2, 1, 0, 1);
    for (double& e : y) e *= 2;
    return y;
  };
  const auto fdx = test::finite_difference(ref_fn, {x, w}, 0, dy.data), fdw = test::finite_difference(ref_fn, {x, w}, 1, dy.data);
  for (KernelVariant v : kernel_variants()) {
    ScopedKernelVariant use(v);
    auto r = test::run_op({x, w}, [&](Graph& g, const std::vector<Tensor>& in) {
      return ops::add(g, ops::conv_transpose2d(g, in[0], in[1], Tensor(), p), ops::conv_transpose2d(g, in[0], in[1], Tensor(), p));
    }, &dy.data);
    test::expect_close(r.grads[0], fdx, 2e-5, 1e-4, "dx accumulated" + variant_tag(v));
    test::expect_close(r.grads[1], fdw, 2e-5, 1e-4, "dw accumulated" + variant_tag(v));
  }
}

TEST(ConvTranspose2d, ReplaysAreBitwiseIdentical) {
  const Case c{Shape{2, 8, 9, 13}, Shape{8, 4, 4, 4}, 2, 1, 0, 1, true};
  auto in = inputs(c, 330);
  auto ys = ops::conv_transpose2d_output_shape(c.x, c.w, ops::ConvTranspose2dParams::square(2, 1));
  HostTensor dy = test::random_tensor(ys, 331);
  for (KernelVariant v : kernel_variants()) {
    ScopedKernelVariant use(v);
    test::expect_bitwise_replay(in, device(c), &dy.data, std::string("conv_transpose2d") + variant_tag(v));
  }
}

// Under the tiled variant the transposed convolution and its gradients run on the tiled conv2d
// kernels (forward = backward data, and so on).
TEST(ConvTranspose2d, TiledVariantRecordsTheTiledKernels) {
  bool tiled = false;
  for (KernelVariant v : kernel_variants()) tiled = tiled || v == KernelVariant::Tiled;
  if (!tiled) GTEST_SKIP() << "device cannot run the tiled kernels";
  ScopedKernelVariant use(KernelVariant::Tiled);
  const KernelCache& kc = test::ctx().kernels();
  const char* shaders[] = {"conv2d_tiled", "conv2d_tiled_bwd_data", "conv2d_tiled_bwd_weight"};
  std::vector<size_t> before;
  for (const char* s : shaders) before.push_back(kc.requests(s));
  const size_t others = kc.requests("conv2d_direct") + kc.requests("conv2d_bwd_data") + kc.requests("conv2d");
  Graph g(test::ctx());
  Tensor x = g.input(Shape{1, 4, 3, 5}, "x"), w = g.input(Shape{4, 3, 4, 4}, "w");
  x.set_requires_grad(true);
  w.set_requires_grad(true);
  g.backward(ops::sum(g, ops::conv_transpose2d(g, x, w, Tensor(), ops::ConvTranspose2dParams::square(2, 1))));
  for (size_t i = 0; i < std::size(shaders); ++i) EXPECT_GT(kc.requests(shaders[i]), before[i]) << shaders[i];
  EXPECT_EQ(kc.requests("conv2d_direct") + kc.requests("conv2d_bwd_data") + kc.requests("conv2d"), others);
}

TEST(ConvTranspose2d, BadInputs) {
  Graph g(test::ctx());
  Tensor x = g.input(Shape{1, 3, 4, 4}, "x"), w = g.input(Shape{4, 2, 4, 4}, "w"), w3 = g.input(Shape{3, 2, 4}, "w3");
  Tensor wok = g.input(Shape{3, 2, 4, 4}, "wok"), b = g.input(Shape{5}, "b");
  const size_t before = g.rec().command_count();
  try {
    ops::conv_transpose2d(g, x, w, Tensor(), ops::ConvTranspose2dParams::square(2, 1));
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("conv_transpose2d"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("[4, 2, 4, 4]"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ops::conv_transpose2d(g, x, w3, Tensor(), {}), Error);
  EXPECT_THROW(ops::conv_transpose2d(g, x, wok, b, ops::ConvTranspose2dParams::square(2, 1)), Error);
  EXPECT_THROW(ops::conv_transpose2d(g, x, wok, Tensor(), ops::ConvTranspose2dParams::square(2, 1, 2)), Error);
  EXPECT_THROW(ops::conv_transpose2d(g, x, wok, Tensor(), ops::ConvTranspose2dParams::square(0, 1)), Error);
  EXPECT_EQ(g.rec().command_count(), before);
}

}  // namespace
}  // namespace epc
