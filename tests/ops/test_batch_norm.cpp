// batch_norm2d: forward (training and eval) vs the CPU reference, running averages,
// gradients vs finite differences, replay bits and bad input.
#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <string>

#include "engine/ops/batch_norm.hpp"
#include "engine/ops/elementwise.hpp"
#include "engine/ops/reduce.hpp"
#include "tests/reference/batch_norm_ref.hpp"
#include "tests/support/kernel_variants.hpp"
#include "tests/support/op_harness.hpp"
#include "tests/support/test_env.hpp"

namespace epc {
namespace {

using test::HostTensor;

// The op under test with running statistics initialised to (mean 0.25, var 2.0).
test::DeviceOp bn_op(bool training, Tensor* run_mean = nullptr, Tensor* run_var = nullptr) {
  return [=](Graph& g, const std::vector<Tensor>& in) {
    const int64_t C = in[0].shape()[1];
    ops::BatchNorm2d bn{in[1], in[2], g.alloc(Shape{C}, "rm"), g.alloc(Shape{C}, "rv")};
    ops::fill(g, bn.running_mean, 0.25f);
    ops::fill(g, bn.running_var, 2.0f);
    if (run_mean) *run_mean = bn.running_mean;
    if (run_var) *run_var = bn.running_var;
    return ops::batch_norm2d(g, in[0], bn, training);
  };
}

std::vector<double> bn_ref(const std::vector<std::vector<double>>& in, const Shape& s, bool training) {
  const int64_t C = s[1];
  return ref::batch_norm2d<double>(in[0], s[0], C, s[2] * s[3], in[1], in[2], training,
                                   std::vector<double>(size_t(C), 0.25), std::vector<double>(size_t(C), 2.0), 1e-5);
}

const Shape kShapes[] = {Shape{2, 3, 5, 7}, Shape{1, 8, 16, 16}, Shape{4, 5, 1, 3}, Shape{3, 2, 33, 65}};

// Training takes one-dispatch kernels for small channels on lanes8 devices
// (batch_norm_small*.comp) and the three-pass ones elsewhere; EPC_BN_CHUNKED=1 forces the
// latter. Runs `body` under both, with the kernels' name for messages.
template <class Body>
void for_both_kernels(Body body) {
  for (bool chunked : {false, true}) {
    if (chunked) setenv("EPC_BN_CHUNKED", "1", 1);
    body(std::string(chunked ? " (three-pass)" : " (small-channel)"));
    unsetenv("EPC_BN_CHUNKED");
  }
}

TEST(BatchNorm, ForwardMatchesReferenceInBothModes) {
  for_both_kernels([&](const std::string& kernels) {
  for (bool training : {true, false})
    for (const Shape& s : kShapes) {
      HostTensor x = test::random_tensor(s, 71, -2.f, 3.f);
      HostTensor gamma = test::random_tensor(Shape{s[1]}, 72, 0.5f, 1.5f), beta = test::random_tensor(Shape{s[1]}, 73);
      auto r = test::run_op({x, gamma, beta}, bn_op(training));
      auto expect = bn_ref({test::to_double(x.data), test::to_double(gamma.data), test::to_double(beta.data)}, s, training);
      // Normalised values are O(1); float32 statistics over <= 8.6k values: 1e-5.
      test::expect_close(r.output, expect, 1e-5, 1e-5, std::string(training ? "train " : "eval ") + s.str() + kernels);
    }
  });
}

TEST(BatchNorm, TrainingUpdatesRunningAverages) {
  for_both_kernels([&](const std::string& kernels) {
  const Shape s{2, 3, 6, 5};
  HostTensor x = test::random_tensor(s, 74, -1.f, 2.f);
  HostTensor gamma = test::random_tensor(Shape{3}, 75), beta = test::random_tensor(Shape{3}, 76);
  Tensor rm, rv;
  test::OpGraph og({x, gamma, beta}, bn_op(true, &rm, &rv));
  og.graph().fetch(rm);
  og.graph().fetch(rv);
  og.run();
  std::vector<double> mean, var;
  ref::batch_norm2d<double>(test::to_double(x.data), 2, 3, 30, test::to_double(gamma.data), test::to_double(beta.data),
                            true, {0, 0, 0}, {1, 1, 1}, 1e-5, &mean, &var);
  std::vector<double> em, ev;
  for (int c = 0; c < 3; ++c) {
    em.push_back(0.9 * 0.25 + 0.1 * mean[size_t(c)]);
    ev.push_back(0.9 * 2.0 + 0.1 * var[size_t(c)]);
  }
  test::expect_close(og.graph().read(rm), em, 1e-6, 1e-6, "running mean" + kernels);
  test::expect_close(og.graph().read(rv), ev, 1e-6, 1e-6, "running var" + kernels);
  });
}

TEST(BatchNorm, GradientsMatchFiniteDifferences) {
  for_both_kernels([&](const std::string& kernels) {
  for (bool training : {true, false})
    for (const Shape& s : {Shape{2, 3, 4, 5}, Shape{3, 2, 3, 1}}) {
      HostTensor x = test::random_tensor(s, 77, -2.f, 2.f);
      HostTensor gamma = test::random_tensor(Shape{s[1]}, 78, 0.5f, 1.5f), beta = test::random_tensor(Shape{s[1]}, 79);
      Shape out = s;
      HostTensor dy = test::random_tensor(out, 80);
      auto r = test::run_op({x, gamma, beta}, bn_op(training), &dy.data);
      auto ref_fn = [&](const std::vector<std::vector<double>>& in) { return bn_ref(in, s, training); };
      const std::string what = std::string(training ? "train " : "eval ") + s.str() + kernels;
      // The training-mode dx is a difference of O(1) terms: 2e-5 absolute.
      for (size_t i = 0; i < 3; ++i)
        test::expect_close(r.grads[i], test::finite_difference(ref_fn, {x, gamma, beta}, i, dy.data), 2e-5, 1e-4,
                           what + " input " + std::to_string(i));
    }
  });
}

TEST(BatchNorm, ReplaysAreBitwiseIdentical) {
  const Shape s{4, 6, 17, 19};
  HostTensor x = test::random_tensor(s, 81), gamma = test::random_tensor(Shape{6}, 82), beta = test::random_tensor(Shape{6}, 83);
  HostTensor dy = test::random_tensor(s, 84);
  test::expect_bitwise_replay({x, gamma, beta}, bn_op(true), &dy.data, "batch_norm2d training");
}

// The fused relu gives the bits of batch_norm2d followed by ops::relu: output, dx, dgamma, dbeta,
// on a vec4-aligned shape and one that takes the scalar head and tail of every plane.
TEST(BatchNorm, FusedReluMatchesBatchNormThenReluBitwise) {
  for_both_kernels([&](const std::string& kernels) {
  for (bool training : {true, false})
    for (const Shape& s : {Shape{2, 3, 8, 8}, Shape{3, 2, 5, 7}}) {
      HostTensor x = test::random_tensor(s, 85, -2.f, 2.f);
      HostTensor gamma = test::random_tensor(Shape{s[1]}, 86, 0.5f, 1.5f), beta = test::random_tensor(Shape{s[1]}, 87);
      HostTensor dy = test::random_tensor(s, 88);
      auto op = [training](bool fused) -> test::DeviceOp {
        return [=](Graph& g, const std::vector<Tensor>& in) {
          const int64_t C = in[0].shape()[1];
          ops::BatchNorm2d bn{in[1], in[2], g.alloc(Shape{C}, "rm"), g.alloc(Shape{C}, "rv")};
          ops::fill(g, bn.running_mean, 0.25f);
          ops::fill(g, bn.running_var, 2.0f);
          return fused ? ops::batch_norm2d(g, in[0], bn, training, true)
                       : ops::relu(g, ops::batch_norm2d(g, in[0], bn, training));
        };
      };
      auto fused = test::run_op({x, gamma, beta}, op(true), &dy.data);
      auto plain = test::run_op({x, gamma, beta}, op(false), &dy.data);
      const std::string what = std::string(training ? "train " : "eval ") + s.str() + kernels;
      EXPECT_EQ(fused.output, plain.output) << what;
      for (size_t i = 0; i < 3; ++i) EXPECT_EQ(fused.grads[i], plain.grads[i]) << what << " gradient " << i;
    }
  });
}

// The texel-buffer kernels (lavapipe's default) and their storage-buffer twins give the same
// bits, on aligned planes, on odd planes (scalar heads and tails) and with the fused relu; a
// tensor that no RGBA32F view covers (210 floats) takes the storage-buffer kernels by itself.
TEST(BatchNorm, TexelAndStorageBufferPathsAgreeBitwise) {
  if (!test::supports_variant(KernelVariant::Lanes8)) GTEST_SKIP() << "no lanes8 on this device";
  for (bool training : {true, false})
    for (bool relu : {false, true})
      for (const Shape& s : {Shape{2, 3, 8, 8}, Shape{4, 3, 7, 9}, Shape{3, 2, 5, 7}}) {
        HostTensor x = test::random_tensor(s, 89, -2.f, 2.f);
        HostTensor gamma = test::random_tensor(Shape{s[1]}, 90, 0.5f, 1.5f), beta = test::random_tensor(Shape{s[1]}, 91);
        HostTensor dy = test::random_tensor(s, 92);
        auto op = [=](Graph& g, const std::vector<Tensor>& in) {
          const int64_t C = in[0].shape()[1];
          ops::BatchNorm2d bn{in[1], in[2], g.alloc(Shape{C}, "rm"), g.alloc(Shape{C}, "rv")};
          ops::fill(g, bn.running_mean, 0.25f);
          ops::fill(g, bn.running_var, 2.0f);
          return ops::batch_norm2d(g, in[0], bn, training, relu);
        };
        const std::string what = std::string(training ? "train " : "eval ") + (relu ? "relu " : "") + s.str();
        const bool texel = s.numel() % 4 == 0;
        for_both_kernels([&](const std::string& kernels) {
          const bool small = training && kernels == " (small-channel)";
          test::expect_texel_inputs_agree({x, gamma, beta}, op, &dy.data,
                                          small ? "batch_norm_small_texel" : "batch_norm_texel", texel, what + kernels);
          test::expect_texel_inputs_agree({x, gamma, beta}, op, &dy.data,
                                          small ? "batch_norm_small_bwd_texel" : "batch_norm_bwd_data_texel", texel,
                                          what + kernels);
        });
      }
}

// Which kernels a training batch norm takes: one dispatch each way for channels of at most
// 16,384 values on lanes8 devices, three each way above (and under EPC_BN_CHUNKED=1); the
// two give the same values up to rounding (the sums run in another order).
TEST(BatchNorm, SmallChannelsTakeOneDispatchEachWay) {
  if (!test::supports_variant(KernelVariant::Lanes8)) GTEST_SKIP() << "no lanes8 on this device";
  auto dispatches = [](const Shape& s) {
    Graph g(test::ctx());
    Tensor x = g.input(s, "x");
    x.set_requires_grad(true);
    Tensor gamma = g.input(Shape{s[1]}, "gamma"), beta = g.input(Shape{s[1]}, "beta");
    gamma.set_requires_grad(true);
    beta.set_requires_grad(true);
    ops::BatchNorm2d bn{gamma, beta, g.alloc(Shape{s[1]}, "rm"), g.alloc(Shape{s[1]}, "rv")};
    const size_t before = g.rec().dispatch_count();
    Tensor y = ops::batch_norm2d(g, x, bn, true, true);
    const size_t forward = g.rec().dispatch_count() - before;
    g.backward(ops::sum(g, y));
    return std::pair{forward, g.rec().dispatch_count() - before - forward};
  };
  const auto small = dispatches(Shape{4, 3, 64, 64});  // 16,384 values a channel
  EXPECT_EQ(small.first, 1u);
  const auto large = dispatches(Shape{4, 3, 64, 65});
  EXPECT_EQ(large.first, 3u);
  EXPECT_EQ(large.second, small.second + 2) << "backward: one dispatch against three";  // the rest is the sum's
  // Same values, up to rounding, on the largest small shape.
  const Shape s{4, 3, 64, 64};
  HostTensor x = test::random_tensor(s, 93, -2.f, 3.f), dy = test::random_tensor(s, 94);
  HostTensor gamma = test::random_tensor(Shape{3}, 95, 0.5f, 1.5f), beta = test::random_tensor(Shape{3}, 96);
  std::vector<test::OpResult> r;
  for_both_kernels([&](const std::string&) { r.push_back(test::run_op({x, gamma, beta}, bn_op(true), &dy.data)); });
  test::expect_close(r[0].output, test::to_double(r[1].output), 1e-5, 1e-5, "output");
  for (size_t i = 0; i < 3; ++i)
    test::expect_close(r[0].grads[i], test::to_double(r[1].grads[i]), 1e-4, 1e-4, "gradient " + std::to_string(i));
  // Without a gradient for x (flags without kWantDx, a placeholder bound for dx) the
  // small-channel backward still gives dgamma and dbeta, bit for bit those of the run with dx.
  Graph g(test::ctx());
  Tensor xi = g.input(s, "x"), gi = g.input(Shape{3}, "gamma"), bi = g.input(Shape{3}, "beta");
  gi.set_requires_grad(true);
  bi.set_requires_grad(true);
  ops::BatchNorm2d bn{gi, bi, g.alloc(Shape{3}, "rm"), g.alloc(Shape{3}, "rv")};
  ops::fill(g, bn.running_mean, 0.0f);
  ops::fill(g, bn.running_var, 1.0f);
  Tensor dyi = g.input(s, "dy");
  g.backward(ops::sum(g, ops::mul(g, ops::batch_norm2d(g, xi, bn, true), dyi)));
  for (const Tensor& t : {g.grad(gi), g.grad(bi)}) g.fetch(t);
  g.set_input(xi, x.data);
  g.set_input(gi, gamma.data);
  g.set_input(bi, beta.data);
  g.set_input(dyi, dy.data);
  g.run();
  EXPECT_EQ(g.read(g.grad(gi)), r[0].grads[1]);
  EXPECT_EQ(g.read(g.grad(bi)), r[0].grads[2]);
}

TEST(BatchNorm, BadInputsThrowAndRecordNothing) {
  Graph g(test::ctx());
  Tensor x = g.input(Shape{2, 3, 4, 4}, "x");
  Tensor c3 = g.input(Shape{3}, "c3"), c4 = g.input(Shape{4}, "c4");
  Tensor x3 = g.input(Shape{2, 3, 4}, "x3"), x1 = g.input(Shape{1, 3, 1, 1}, "x1");
  const size_t before = g.rec().command_count();
  try {
    ops::batch_norm2d(g, x, {c3, c4, c3, c3}, true);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("batch_norm2d"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("[4]"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ops::batch_norm2d(g, x3, {c3, c3, c3, c3}, true), Error);
  EXPECT_THROW(ops::batch_norm2d(g, x1, {c3, c3, c3, c3}, true), Error);
  EXPECT_THROW(ops::batch_norm2d(g, x, {c3, c3, c3, c3, 0.1f, 0.0f}, true), Error);
  EXPECT_EQ(g.rec().command_count(), before);
}

}  // namespace
}  // namespace epc
