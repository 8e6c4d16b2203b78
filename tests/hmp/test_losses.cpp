// hmp::masked_mean and hmp::neg_log_one_minus: forward vs the CPU reference, backward vs
// central finite differences of the double reference, the eps clamp, bitwise replay and bad
// inputs.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "engine/error.hpp"
#include "hmp/losses.hpp"
#include "tests/reference/losses_ref.hpp"
#include "tests/support/kernel_variants.hpp"
#include "tests/support/op_harness.hpp"
#include "tests/support/test_env.hpp"

namespace epc {
namespace {

using test::HostTensor;
using test::random_tensor;

struct MaskCase {
  Shape x, mask;
};
// Broadcast masks (HW % 4 == 0 takes the vec4 path, odd HW the scalar one), same-shape masks
// of rank 4 and 1, and a tensor larger than one partial chunk.
const MaskCase kMaskCases[] = {{Shape{2, 3, 7, 9}, Shape{2, 1, 7, 9}},   {Shape{3, 3, 4, 8}, Shape{3, 1, 4, 8}},
                               {Shape{2, 1, 5, 5}, Shape{2, 1, 5, 5}},   {Shape{37}, Shape{37}},
                               {Shape{4, 3, 64, 52}, Shape{4, 1, 64, 52}}, {Shape{1, 2, 3, 3}, Shape{1, 2, 3, 3}}};

std::function<std::vector<double>(const std::vector<std::vector<double>>&)> masked_ref(const MaskCase& c, double eps) {
  const bool bcast = c.x != c.mask;
  const int C = bcast ? int(c.x[1]) : 1, hw = bcast ? int(c.x[2] * c.x[3]) : 1;
  return [=](const std::vector<std::vector<double>>& in) {
    return std::vector<double>{ref::masked_mean<double>(in[0], in[1], bcast, C, hw, eps)};
  };
}

// masked_mean through texel buffers (lavapipe's default where x and the mask take RGBA32F
// views) and storage buffers: the same bits, forward and both gradients, every mask case.
TEST(Losses, MaskedMeanTexelAndStorageBufferPathsAgreeBitwise) {
  if (!test::supports_variant(KernelVariant::Lanes8)) GTEST_SKIP() << "no lanes8 on this device";
  for (const auto& c : kMaskCases) {
    HostTensor x = random_tensor(c.x, 31), m = random_tensor(c.mask, 32, 0.f, 1.f);
    const std::vector<float> dy{1.25f};
    test::expect_texel_inputs_agree(
        {x, m}, [](Graph& g, const std::vector<Tensor>& in) { return hmp::masked_mean(g, in[0], in[1]); }, &dy,
        "masked_mean_texel", c.x.numel() % 4 == 0 && c.mask.numel() % 4 == 0, "masked_mean " + c.x.str() + " " + c.mask.str());
  }
}

TEST(Losses, MaskedMeanMatchesReference) {
  for (const auto& c : kMaskCases) {
    HostTensor x = random_tensor(c.x, 31), m = random_tensor(c.mask, 32, 0.f, 1.f);
    auto r = test::run_op({x, m}, [](Graph& g, const std::vector<Tensor>& in) { return hmp::masked_mean(g, in[0], in[1]); });
    EXPECT_EQ(r.shape, Shape{1});
    auto expect = masked_ref(c, 1e-6)({test::to_double(x.data), test::to_double(m.data)});
    // Chunked float32 sums of up to 32k terms |x m| <= 1: relative error of num and den
    // ~1e-6; their ratio within 1e-5 relative (x is signed, so also 1e-6 absolute).
    test::expect_close(r.output, expect, 1e-6, 1e-5, "masked_mean " + c.x.str() + " " + c.mask.str());
  }
}

TEST(Losses, MaskedMeanBackwardMatchesFiniteDifferences) {
  for (const auto& c : {kMaskCases[0], kMaskCases[1], kMaskCases[2], kMaskCases[3]}) {
    HostTensor x = random_tensor(c.x, 33), m = random_tensor(c.mask, 34, 0.f, 1.f);
    std::vector<float> dy = {1.25f};
    auto r = test::run_op({x, m}, [](Graph& g, const std::vector<Tensor>& in) { return hmp::masked_mean(g, in[0], in[1]); }, &dy);
    auto fn = masked_ref(c, 1e-6);
    const std::string what = "masked_mean " + c.x.str() + " " + c.mask.str();
    // Linear in x (FD exact to rounding) and a smooth ratio in m: float32 rounding of the
    // sums and the quotient, 1e-5 relative.
    test::expect_close(r.grads[0], test::finite_difference(fn, {x, m}, 0, dy), 1e-7, 1e-5, what + " dx");
    test::expect_close(r.grads[1], test::finite_difference(fn, {x, m}, 1, dy), 1e-6, 1e-4, what + " dmask");
  }
}

TEST(Losses, MaskedMeanOfConstantAndEmptyMask) {
  const Shape s{2, 3, 5, 7};
  HostTensor x{s, std::vector<float>(size_t(s.numel()), 0.625f)};
  HostTensor m = random_tensor(Shape{2, 1, 5, 7}, 35, 0.f, 1.f);
  auto r = test::run_op({x, m}, [](Graph& g, const std::vector<Tensor>& in) { return hmp::masked_mean(g, in[0], in[1]); });
  EXPECT_NEAR(r.output[0], 0.625f, 1e-6f);  // the mask is broadcast in the denominator too
  // An all-zero mask: 0 / max(0, eps) = 0, and the mask's gradient sees the clamped
  // denominator (d/dm = g * sum_c x / eps), the x gradient is 0.
  HostTensor z{Shape{2, 1, 5, 7}, std::vector<float>(70, 0.0f)};
  std::vector<float> dy = {1.0f};
  auto rz = test::run_op({x, z}, [](Graph& g, const std::vector<Tensor>& in) { return hmp::masked_mean(g, in[0], in[1], 1e-3f); }, &dy);
  EXPECT_EQ(rz.output[0], 0.0f);
  for (float v : rz.grads[0]) EXPECT_EQ(v, 0.0f);
  for (float v : rz.grads[1]) EXPECT_NEAR(v, 3 * 0.625f / 1e-3f, 1e-2f);
}

TEST(Losses, NegLogOneMinusMatchesReferenceAndClamps) {
  for (const Shape& s : {Shape{7}, Shape{2, 1, 9, 13}, Shape{3, 1, 16, 16}}) {
    HostTensor x = random_tensor(s, 36, 0.f, 0.99f);
    HostTensor dy = random_tensor(s, 37);
    auto r = test::run_op({x}, [](Graph& g, const std::vector<Tensor>& in) { return hmp::neg_log_one_minus(g, in[0]); }, &dy.data);
    auto fn = [](const std::vector<std::vector<double>>& in) { return ref::neg_log_one_minus<double>(in[0], double(hmp::kNegLogMax)); };
    // Vulkan's log has 2^-21 absolute error on [0.5, 2] and 3 ulp elsewhere: 1e-6 + 1e-6 relative.
    test::expect_close(r.output, fn({test::to_double(x.data)}), 1e-6, 1e-6, "neg_log " + s.str());
    // dy / (1 - s): one float division, against the double central difference.
    test::expect_close(r.grads[0], test::finite_difference(fn, {x}, 0, dy.data, 1e-6), 1e-6, 1e-5,
                       "neg_log grad " + s.str());
  }
  // The clamp: S <= 0 gives 0 (gradient 0 below 0), S >= 1 gives -log(1e-6) with gradient 0.
  HostTensor edge{Shape{5}, {-0.5f, 0.0f, 1.0f, 2.0f, 0.5f}};
  std::vector<float> ones(5, 1.0f);
  auto r = test::run_op({edge}, [](Graph& g, const std::vector<Tensor>& in) { return hmp::neg_log_one_minus(g, in[0]); }, &ones);
  EXPECT_EQ(r.output[0], 0.0f);
  EXPECT_EQ(r.output[1], 0.0f);
  EXPECT_NEAR(r.output[2], -std::log(1.0 - double(hmp::kNegLogMax)), 1e-2);
  EXPECT_NEAR(r.output[3], r.output[2], 1e-6f);
  EXPECT_TRUE(std::isfinite(r.output[2]));
  EXPECT_NEAR(r.output[4], std::log(2.0), 1e-6);
  EXPECT_EQ(r.grads[0][0], 0.0f);
  EXPECT_EQ(r.grads[0][1], 1.0f);  // the closed interval: the gradient passes at S = 0
  EXPECT_EQ(r.grads[0][2], 0.0f);
  EXPECT_EQ(r.grads[0][3], 0.0f);
  EXPECT_NEAR(r.grads[0][4], 2.0f, 1e-6f);
}

TEST(Losses, ReplaysAreBitwiseIdentical) {
  HostTensor x = random_tensor(Shape{4, 3, 32, 40}, 38), m = random_tensor(Shape{4, 1, 32, 40}, 39, 0.f, 1.f);
  std::vector<float> dy = {0.5f};
  test::expect_bitwise_replay({x, m}, [](Graph& g, const std::vector<Tensor>& in) { return hmp::masked_mean(g, in[0], in[1]); },
                              &dy, "masked_mean");
  HostTensor s = random_tensor(Shape{2, 1, 17, 19}, 40, 0.f, 1.f), ds = random_tensor(Shape{2, 1, 17, 19}, 41);
  test::expect_bitwise_replay({s}, [](Graph& g, const std::vector<Tensor>& in) { return hmp::neg_log_one_minus(g, in[0]); },
                              &ds.data, "neg_log_one_minus");
}

TEST(Losses, BadInputsThrowAndRecordNothing) {
  Graph g(test::ctx());
  Tensor x = g.input(Shape{2, 3, 8, 8}, "x");
  Tensor wrong = g.input(Shape{2, 1, 8, 7}, "wrong"), two = g.input(Shape{2, 2, 8, 8}, "two");
  Tensor flat = g.input(Shape{128}, "flat");
  const size_t before = g.rec().command_count();
  for (const Tensor* m : {&wrong, &two, &flat}) {
    try {
      hmp::masked_mean(g, x, *m);
      ADD_FAILURE() << "mask " << m->shape().str() << " accepted";
    } catch (const Error& e) {
      const std::string w = e.what();
      EXPECT_NE(w.find("masked_mean"), std::string::npos) << w;
      EXPECT_NE(w.find("[2, 3, 8, 8]"), std::string::npos) << w;
      EXPECT_NE(w.find(m->shape().str()), std::string::npos) << w;
    }
  }
  EXPECT_THROW(hmp::masked_mean(g, x, Tensor()), Error);
  EXPECT_THROW(hmp::masked_mean(g, x, x, 0.0f), Error);
  EXPECT_THROW(hmp::neg_log_one_minus(g, Tensor()), Error);
  EXPECT_EQ(g.rec().command_count(), before);
  EXPECT_FALSE(g.rec().poisoned());
}

}  // namespace
}  // namespace epc
