// Visibility from the forward-splatted range map (Wang et al. 2018): identities, the
// fixed-point kernel against its bit-exact CPU replica and against the exact bilinear splat
// (error bound k * 2^-15 at a pixel reached by k taps, see hmp/visibility.hpp), non-finite
// and far-away flow, the wrap guard, determinism and argument checks.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "engine/error.hpp"
#include "hmp/visibility.hpp"
#include "tests/reference/visibility_ref.hpp"
#include "tests/support/op_harness.hpp"
#include "tests/support/test_env.hpp"

namespace epc {
namespace {

using test::HostTensor;
using test::random_tensor;

std::vector<float> run_visibility(const HostTensor& flow) {
  return test::run_op({flow}, [](Graph& g, const std::vector<Tensor>& in) { return hmp::visibility(g, in[0]); }).output;
}

TEST(Visibility, ZeroFlowIsAllOnes) {
  for (const Shape& s : {Shape{1, 2, 5, 7}, Shape{3, 2, 8, 12}}) {
    HostTensor flow{s, std::vector<float>(size_t(s.numel()), 0.0f)};
    auto v = run_visibility(flow);
    ASSERT_EQ(v.size(), size_t(s[0] * s[2] * s[3]));
    for (float x : v) EXPECT_EQ(x, 1.0f) << s.str();
  }
}

TEST(Visibility, FlowOntoOneColumnLeavesTheOthersZero) {
  // Every pixel of view s goes to column 4 (same row) of view t: column 4 is reached W times
  // (V = 1), every other column never (V = 0), exactly. Batch 1 uses column 0 and a
  // sub-pixel row shift of 0.5 (rows split evenly, still all reached).
  const int64_t n = 2, h = 6, w = 11, hw = h * w;
  HostTensor flow{Shape{n, 2, h, w}, std::vector<float>(size_t(n * 2 * hw), 0.0f)};
  for (int64_t i = 0; i < hw; ++i) {
    flow.data[size_t(i)] = 4.0f - float(i % w);
    flow.data[size_t(2 * hw + i)] = 0.0f - float(i % w);
    flow.data[size_t(3 * hw + i)] = 0.5f;
  }
  auto v = run_visibility(flow);
  for (int64_t b = 0; b < n; ++b)
    for (int64_t i = 0; i < hw; ++i) {
      const int64_t col = b == 0 ? 4 : 0;
      // Batch 1: targets (0, y + 0.5) split evenly over rows y and y + 1, so every row of
      // column 0 (row 0 too) receives at least W * 0.5 >= 1.
      EXPECT_EQ(v[size_t(b * hw + i)], i % w == col ? 1.0f : 0.0f) << b << " " << i;
    }
}

TEST(Visibility, MatchesFixedPointReplicaAndExactSplat) {
  for (const Shape& s : {Shape{1, 2, 5, 7}, Shape{2, 2, 9, 13}, Shape{3, 2, 16, 20}}) {
    const int64_t n = s[0], h = s[2], w = s[3];
    // Sub-pixel flow of a few pixels: partial occlusions and holes, plus targets off the image.
    HostTensor flow = random_tensor(s, 51, -2.5f, 2.5f);
    auto v = run_visibility(flow);
    // The kernel's integer arithmetic is exact and order-independent: bit-identical to the replica.
    auto fixed = ref::visibility_fixed(flow.data, n, h, w);
    ASSERT_EQ(v.size(), fixed.size());
    EXPECT_EQ(std::memcmp(v.data(), fixed.data(), v.size() * sizeof(float)), 0) << s.str();
    // Against the exact bilinear splat: within k * 2^-15 (k taps reach the pixel).
    auto exact = ref::visibility_exact<double>(test::to_double(flow.data), n, h, w);
    auto k = ref::tap_counts(flow.data, n, h, w);
    size_t zeros = 0, ones = 0;
    for (size_t i = 0; i < v.size(); ++i) {
      EXPECT_LE(std::abs(double(v[i]) - exact[i]), k[i] * std::ldexp(1.0, -15) + 1e-12) << s.str() << " " << i;
      zeros += v[i] == 0.0f;
      ones += v[i] == 1.0f;
    }
    EXPECT_GT(ones, 0u) << s.str();
    if (h * w > 100) {
      EXPECT_GT(zeros, 0u) << s.str();
      EXPECT_LT(ones, v.size()) << s.str();
    }
  }
}

TEST(Visibility, NonFiniteAndFarFlowSplatsNothing) {
  // One row of 8: pixel 0 NaN, 1 +inf, 2 -1e30, 3 far right, 4 at exactly x = -1 (only taps at
  // x = -1 and 0: weight 0 at x = 0), the rest stay put.
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  HostTensor flow{Shape{1, 2, 1, 8}, {nan, inf, -1e30f, 1e9f, -5.0f, 0, 0, 0, 0, 0, 0, 0, 0, nan, 0, 0}};
  auto v = run_visibility(flow);
  const float expect[8] = {0, 0, 0, 0, 0, 0, 1, 1};  // pixel 5: its v is NaN
  for (int i = 0; i < 8; ++i) EXPECT_EQ(v[size_t(i)], expect[i]) << i;
}

TEST(Visibility, RangeOf65536IsNotLostToWrapAround) {
  // 65536 pixels of one row all land on x = 0: a fixed-point sum of exactly 2^16 * 2^16 = 2^32,
  // which wraps a 32-bit counter to 0; the wrap flag keeps V = 1.
  const int64_t w = 65536;
  HostTensor flow{Shape{1, 2, 1, w}, std::vector<float>(size_t(2 * w), 0.0f)};
  for (int64_t x = 0; x < w; ++x) flow.data[size_t(x)] = -float(x);
  auto v = run_visibility(flow);
  EXPECT_EQ(v[0], 1.0f);
  for (int64_t x = 1; x < w; ++x) ASSERT_EQ(v[size_t(x)], 0.0f) << x;
}

TEST(Visibility, ReplaysAreBitwiseIdenticalAndCarryNoGradient) {
  HostTensor flow = random_tensor(Shape{2, 2, 31, 45}, 52, -1.5f, 1.5f);
  test::expect_bitwise_replay({flow}, [](Graph& g, const std::vector<Tensor>& in) { return hmp::visibility(g, in[0]); },
                              nullptr, "visibility");
  Graph g(test::ctx());
  Tensor f = g.input(flow.shape, "flow");
  f.set_requires_grad(true);
  Tensor v = hmp::visibility(g, f);
  EXPECT_FALSE(v.requires_grad());
  EXPECT_EQ(v.shape(), (Shape{2, 1, 31, 45}));
}

// C for a constant forward flow (u, 0) and backward flow (b, 0) on a 1x9 row per image.
std::vector<float> run_consistency(float u, float b) {
  const int64_t w = 9;
  HostTensor fwd{Shape{2, 2, 1, w}, std::vector<float>(size_t(4 * w), 0.0f)};
  HostTensor back = fwd;
  for (int64_t n = 0; n < 2; ++n)
    for (int64_t x = 0; x < w; ++x) {
      fwd.data[size_t(n * 2 * w + x)] = u;
      back.data[size_t(n * 2 * w + x)] = b;
    }
  return test::run_op({fwd, back}, [](Graph& g, const std::vector<Tensor>& in) {
           return hmp::flow_consistency(g, in[0], in[1]);
         }).output;
}

TEST(FlowConsistency, InverseFlowsAgreeInsideTheImageOnly) {
  // F = +2, F_back = -2: consistent where x + 2 lies inside the row (x <= 6); beyond it the
  // sampled backward flow is the zero padding: |2|^2 > 0.01 * 4 + 0.5.
  const std::vector<float> c = run_consistency(2.0f, -2.0f);
  for (size_t i = 0; i < c.size(); ++i) EXPECT_EQ(c[i], (i % 9) <= 6 ? 1.0f : 0.0f) << i;
  // Within the tolerance (x + 1 inside the row: x <= 7).
  const std::vector<float> near = run_consistency(1.0f, -1.5f);  // 0.25 < 0.01 * 3.25 + 0.5
  for (size_t i = 0; i < near.size(); ++i) EXPECT_EQ(near[i], (i % 9) <= 7 ? 1.0f : 0.0f) << i;
  // A backward flow of zero contradicts F = 2 everywhere.
  for (float v : run_consistency(2.0f, 0.0f)) EXPECT_EQ(v, 0.0f);
  const std::vector<float> beyond = run_consistency(1.0f, -1.8f);  // 0.64 > 0.01 * 4.24 + 0.5
  for (float v : beyond) EXPECT_EQ(v, 0.0f);
}

TEST(FlowConsistency, BadInputsThrow) {
  Graph g(test::ctx());
  const Tensor f = g.input(Shape{1, 2, 4, 4}, "f"), other = g.input(Shape{1, 2, 4, 5}, "o"), three = g.input(Shape{1, 3, 4, 4}, "t");
  EXPECT_THROW(hmp::flow_consistency(g, f, other), Error);
  EXPECT_THROW(hmp::flow_consistency(g, f, three), Error);
  EXPECT_THROW(hmp::flow_consistency(g, f, f, 0.01f, 0.0f), Error);
}

TEST(Visibility, BadInputsThrowAndRecordNothing) {
  Graph g(test::ctx());
  Tensor f3 = g.input(Shape{2, 3, 5, 7}, "flow3"), f1 = g.input(Shape{2, 5, 7}, "flow_rank3");
  const size_t before = g.rec().command_count();
  try {
    hmp::visibility(g, f3);
    FAIL() << "3-channel flow accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("visibility"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("[2, 3, 5, 7]"), std::string::npos) << e.what();
  }
  EXPECT_THROW(hmp::visibility(g, f1), Error);
  EXPECT_THROW(hmp::visibility(g, Tensor()), Error);
  EXPECT_EQ(g.rec().command_count(), before);
  EXPECT_FALSE(g.rec().poisoned());
}

}  // namespace
}  // namespace epc
