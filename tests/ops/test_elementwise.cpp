// Element-wise ops: forward vs the CPU reference, backward vs finite differences of the
// double-precision reference, broadcasting, accumulation and bitwise replay.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "engine/error.hpp"
#include "engine/kernel.hpp"
#include "engine/ops/elementwise.hpp"
#include "tests/reference/elementwise_ref.hpp"
#include "tests/support/kernel_variants.hpp"
#include "tests/support/op_harness.hpp"
#include "tests/support/test_env.hpp"

namespace epc {
namespace {

using test::HostTensor;
using test::random_tensor;

struct UnaryCase {
  ops::Unary op;
  float a, b;
  float lo, hi;  // input range: inside the domain and away from kinks (finite differences)
  const char* name;
};

const UnaryCase kUnary[] = {
    {ops::Unary::Relu, 0, 0, -1, 1, "relu"},
    {ops::Unary::LeakyRelu, 0.1f, 0, -1, 1, "leaky_relu"},
    {ops::Unary::Sigmoid, 0, 0, -3, 3, "sigmoid"},
    {ops::Unary::Exp, 0, 0, -2, 2, "exp"},
    {ops::Unary::Log, 0, 0, 0.2f, 3, "log"},
    {ops::Unary::Abs, 0, 0, -1, 1, "abs"},
    {ops::Unary::Sqrt, 0, 0, 0.2f, 3, "sqrt"},
    {ops::Unary::Square, 0, 0, -2, 2, "square"},
    {ops::Unary::Affine, -1.5f, 0.25f, -2, 2, "affine"},
    {ops::Unary::Clamp, -0.5f, 0.5f, -1, 1, "clamp"},
    {ops::Unary::Tanh, 0, 0, -2, 2, "tanh"},
    {ops::Unary::Reciprocal, 0, 0, 0.5f, 2, "reciprocal"},
};

const Shape kShapes[] = {Shape{7}, Shape{3, 5, 9}, Shape{2, 3, 17, 13}};

// Keeps sampled points away from kinks (relu/abs at 0, clamp at its bounds) by more than
// the finite-difference step, so the central difference sees one smooth piece.
void avoid_kinks(HostTensor& t, const UnaryCase& c) {
  for (float& v : t.data) {
    for (float k : {0.0f, c.a, c.b})
      if (std::abs(v - k) < 1e-2f) v = k + 2e-2f;
  }
}

TEST(Elementwise, UnaryForwardMatchesReference) {
  for (const auto& c : kUnary)
    for (const auto& s : kShapes) {
      HostTensor x = random_tensor(s, 11, c.lo, c.hi);
      auto r = test::run_op({x}, [&](Graph& g, const std::vector<Tensor>& in) { return ops::unary(g, c.op, in[0], c.a, c.b); });
      std::vector<double> expect;
      for (float v : x.data) expect.push_back(ref::unary<double>(c.op, v, c.a, c.b));
      // Device transcendental functions are not correctly rounded: a few ulp (1e-6 relative).
      test::expect_close(r.output, expect, 1e-6, 2e-6, std::string(c.name) + " " + s.str());
      EXPECT_EQ(r.shape, s);
    }
}

TEST(Elementwise, UnaryBackwardMatchesFiniteDifferences) {
  for (const auto& c : kUnary)
    for (const auto& s : kShapes) {
      HostTensor x = random_tensor(s, 12, c.lo, c.hi);
      if (c.op == ops::Unary::Relu || c.op == ops::Unary::LeakyRelu || c.op == ops::Unary::Abs ||
          c.op == ops::Unary::Clamp)
        avoid_kinks(x, c);
      HostTensor dy = random_tensor(s, 13);
      auto r = test::run_op({x}, [&](Graph& g, const std::vector<Tensor>& in) { return ops::unary(g, c.op, in[0], c.a, c.b); },
                            &dy.data);
      auto fd = test::finite_difference(
          [&](const std::vector<std::vector<double>>& in) {
            std::vector<double> y;
            for (double v : in[0]) y.push_back(ref::unary<double>(c.op, v, double(c.a), double(c.b)));
            return y;
          },
          {x}, 0, dy.data);
      // float32 product dy * f'(x) against an O(h^2)-exact double difference: 1e-5 relative.
      test::expect_close(r.grads[0], fd, 1e-6, 1e-5, std::string(c.name) + " grad " + s.str());
    }
}

struct BinaryCase {
  ops::Binary op;
  const char* name;
};
const BinaryCase kBinary[] = {{ops::Binary::Add, "add"}, {ops::Binary::Sub, "sub"}, {ops::Binary::Mul, "mul"},
                              {ops::Binary::Div, "div"}, {ops::Binary::Max, "maximum"}, {ops::Binary::Min, "minimum"}};

// (a shape, b shape): equal, channel mask, per-channel bias, scalar, both sides broadcast, and
// per-image scales and per-channel biases with long sums; rows of 16 and 32 (whole chunks per
// row: vec4 loads, splat where broadcast along the row).
const std::pair<Shape, Shape> kBroadcast[] = {
    {Shape{2, 3, 7, 5}, Shape{2, 3, 7, 5}},   {Shape{2, 3, 7, 5}, Shape{2, 1, 7, 5}},
    {Shape{1, 3, 1, 1}, Shape{2, 3, 7, 5}},   {Shape{3, 9}, Shape{1, 1}},
    {Shape{2, 1, 6}, Shape{1, 4, 6}},         {Shape{11}, Shape{11}},
    {Shape{2, 3, 16, 24}, Shape{2, 1, 1, 1}}, {Shape{1, 3, 1, 1}, Shape{2, 3, 9, 17}},
    {Shape{2, 3, 4, 16}, Shape{2, 1, 4, 16}}, {Shape{2, 3, 5, 32}, Shape{2, 3, 5, 1}},
    {Shape{2, 3, 8, 32}, Shape{2, 1, 1, 1}},  {Shape{1, 2, 1, 16}, Shape{3, 2, 5, 16}}};

std::vector<double> binary_ref(ops::Binary op, const std::vector<std::vector<double>>& in, const Shape& a,
                               const Shape& b) {
  return ref::binary_broadcast<double>(op, in[0], a.padded4(), in[1], b.padded4());
}

TEST(Elementwise, BinaryForwardAndBackwardWithBroadcasting) {
  for (const auto& c : kBinary)
    for (const auto& [sa, sb] : kBroadcast) {
      HostTensor a = random_tensor(sa, 21, 0.5f, 2.0f);
      HostTensor b = random_tensor(sb, 22, -2.0f, -0.5f);  // |a - b| >= 1: no max/min ties
      if (c.op == ops::Binary::Div)
        for (float& v : b.data) v = -v;
      Shape out = ops::broadcast_shape(sa, sb, "test");
      HostTensor dy = random_tensor(out, 23);
      auto r = test::run_op({a, b}, [&](Graph& g, const std::vector<Tensor>& in) { return ops::binary(g, c.op, in[0], in[1]); },
                            &dy.data);
      EXPECT_EQ(r.shape, out);
      auto ref_fn = [&](const std::vector<std::vector<double>>& in) { return binary_ref(c.op, in, sa, sb); };
      auto expect = ref_fn({test::to_double(a.data), test::to_double(b.data)});
      const std::string what = std::string(c.name) + " " + sa.str() + " " + sb.str();
      test::expect_close(r.output, expect, 1e-7, 1e-6, what);
      // Broadcast gradients sum up to 1152 float products: 1e-5 relative covers the rounding.
      test::expect_close(r.grads[0], test::finite_difference(ref_fn, {a, b}, 0, dy.data), 1e-5, 1e-5, what + " da");
      test::expect_close(r.grads[1], test::finite_difference(ref_fn, {a, b}, 1, dy.data), 1e-5, 1e-5, what + " db");
    }
}

TEST(Elementwise, SameTensorOnBothSidesAccumulates) {
  HostTensor x = random_tensor(Shape{4, 6}, 31);
  HostTensor dy = random_tensor(Shape{4, 6}, 32);
  auto r = test::run_op({x}, [](Graph& g, const std::vector<Tensor>& in) { return ops::mul(g, in[0], in[0]); }, &dy.data);
  std::vector<double> expect;
  for (size_t i = 0; i < x.data.size(); ++i) expect.push_back(2.0 * x.data[i] * dy.data[i]);
  test::expect_close(r.grads[0], expect, 1e-6, 1e-6, "d(x*x)/dx");
}

TEST(Elementwise, StopGradientPassesValuesButNoGradient) {
  HostTensor x = random_tensor(Shape{2, 3, 5}, 33);
  HostTensor dy = random_tensor(Shape{2, 3, 5}, 34);
  // y = x * sg(x): forward x^2, gradient x dy (only the first factor's path).
  auto r = test::run_op(
      {x}, [](Graph& g, const std::vector<Tensor>& in) { return ops::mul(g, in[0], ops::stop_gradient(g, in[0])); },
      &dy.data);
  std::vector<double> value, grad;
  for (size_t i = 0; i < x.data.size(); ++i) {
    value.push_back(double(x.data[i]) * x.data[i]);
    grad.push_back(double(x.data[i]) * dy.data[i]);
  }
  test::expect_close(r.output, value, 1e-7, 1e-6, "x * sg(x)");
  test::expect_close(r.grads[0], grad, 1e-7, 1e-6, "d(x * sg(x))/dx");
}

TEST(Elementwise, ReplaysAreBitwiseIdentical) {
  HostTensor a = random_tensor(Shape{3, 4, 5, 6}, 41), b = random_tensor(Shape{3, 1, 5, 6}, 42);
  HostTensor dy = random_tensor(Shape{3, 4, 5, 6}, 43);
  test::expect_bitwise_replay(
      {a, b},
      [](Graph& g, const std::vector<Tensor>& in) {
        return ops::sigmoid(g, ops::div(g, ops::exp(g, in[0]), ops::add(g, ops::abs(g, in[1]), ops::exp(g, in[1]))));
      },
      &dy.data, "sigmoid(exp(a) / (|b| + exp(b)))");
}

// The texel-buffer kernels (lavapipe's default where every input fits an RGBA32F view) and
// their storage-buffer twins give the same bits: each unary op forward and backward, each
// binary op over the broadcast cases (scalar heads of odd rows, splats, the long sums).
TEST(Elementwise, TexelAndStorageBufferPathsAgreeBitwise) {
  if (!test::supports_variant(KernelVariant::Lanes8)) GTEST_SKIP() << "no lanes8 on this device";
  for (const auto& c : kUnary)
    for (const Shape& s : {Shape{2, 3, 16, 12}, Shape{3, 5, 9}}) {
      HostTensor x = random_tensor(s, 51, c.lo, c.hi), dy = random_tensor(s, 52);
      auto op = [&](Graph& g, const std::vector<Tensor>& in) { return ops::unary(g, c.op, in[0], c.a, c.b); };
      const bool fits = s.numel() % 4 == 0;
      test::expect_texel_inputs_agree({x}, op, &dy.data, "unary_texel", fits, std::string(c.name) + " " + s.str());
      test::expect_texel_inputs_agree({x}, op, &dy.data, "unary_bwd_texel", fits, std::string(c.name) + " " + s.str());
    }
  for (const auto& c : kBinary)
    for (const auto& [sa, sb] : kBroadcast) {
      HostTensor a = random_tensor(sa, 53, 0.5f, 2.0f), b = random_tensor(sb, 54, 0.5f, 2.0f);
      const Shape out = ops::broadcast_shape(sa, sb, "test");
      HostTensor dy = random_tensor(out, 55);
      auto op = [&](Graph& g, const std::vector<Tensor>& in) { return ops::binary(g, c.op, in[0], in[1]); };
      const std::string what = std::string(c.name) + " " + sa.str() + " " + sb.str();
      test::expect_texel_inputs_agree({a, b}, op, &dy.data, "binary_texel", std::nullopt, what);
    }
  // Which binary kernel the op itself records, without the harness's loss.
  test::ScopedKernelVariant lanes8(KernelVariant::Lanes8);
  for (const auto& [sa, sb] : kBroadcast) {
    Graph g(test::ctx());
    const size_t before = test::ctx().kernels().requests("binary_texel");
    ops::add(g, g.input(sa, "a"), g.input(sb, "b"));
    EXPECT_EQ(test::ctx().kernels().requests("binary_texel") > before, sa.numel() % 4 == 0 && sb.numel() % 4 == 0)
        << sa.str() << " " << sb.str();
  }
}

TEST(Elementwise, BadInputsThrowAndRecordNothing) {
  Graph g(test::ctx());
  Tensor a = g.input(Shape{2, 3, 4, 5}, "a");
  Tensor b = g.input(Shape{2, 2, 4, 5}, "b");
  Tensor c = g.input(Shape{3, 4, 5}, "c");
  const size_t before = g.rec().command_count();
  try {
    ops::add(g, a, b);
    FAIL() << "mismatched shapes accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("add"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("[2, 3, 4, 5]"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("[2, 2, 4, 5]"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ops::mul(g, a, c), Error);
  EXPECT_THROW(ops::clamp(g, a, 1.0f, -1.0f), Error);
  EXPECT_THROW(ops::relu(g, Tensor()), Error);
  EXPECT_THROW(g.alloc(Shape{2, 0, 3}, "empty"), Error);
  EXPECT_EQ(g.rec().command_count(), before);
  EXPECT_FALSE(g.rec().poisoned());
  // The graph is still usable.
  Tensor y = ops::add(g, a, a);
  g.fetch(y);
  std::vector<float> ones(size_t(a.numel()), 1.0f);
  g.set_input(a, ones);
  g.set_input(b, std::vector<float>(size_t(b.numel()), 0.0f));
  g.set_input(c, std::vector<float>(size_t(c.numel()), 0.0f));
  g.run();
  auto out = g.read(y);
  EXPECT_EQ(out[0], 2.0f);
}

}  // namespace
// A broadcast operand's gradient is a sum over the broadcast dims. lavapipe stops every loop
// of an invocation after 65,535 iterations in all, which once cut these sums short (the mean
// depth's gradient summed about half of its 131,072 terms): sums past that length, in rows
// read 4 at a time and element by element, against the double-precision sum.
TEST(Elementwise, BroadcastGradientsPastTheLoopLimitSumEveryTerm) {
  struct Case { Shape full, small; };
  const Case cases[] = {{Shape{4, 3, 128, 256}, Shape{1, 1, 1, 1}},   // rows of 4-multiples, one sum
                        {Shape{4, 1, 128, 255}, Shape{1, 1, 1, 1}},   // element by element
                        {Shape{4, 3, 128, 256}, Shape{4, 1, 1, 1}},   // one sum per image
                        {Shape{1, 1, 70000, 4}, Shape{1, 1, 1, 4}}};  // whole rows in the target: 70,000 terms each
  for (const Case& c : cases) {
    HostTensor x = random_tensor(c.full, 41, 0.5f, 2.0f), s = random_tensor(c.small, 42, 0.5f, 2.0f);
    HostTensor dy = random_tensor(c.full, 43);
    auto r = test::run_op({x, s}, [](Graph& g, const std::vector<Tensor>& in) { return ops::binary(g, ops::Binary::Mul, in[0], in[1]); },
                          &dy.data);
    // d/ds of sum(dy * x * s): each element of s sums dy * x over the positions it multiplies.
    std::vector<double> expect(s.data.size(), 0.0);
    const int64_t N = c.full[0], C = c.full[1], H = c.full[2], W = c.full[3];
    for (int64_t n = 0; n < N; ++n)
      for (int64_t ch = 0; ch < C; ++ch)
        for (int64_t h = 0; h < H; ++h)
          for (int64_t w = 0; w < W; ++w) {
            const int64_t i = ((n * C + ch) * H + h) * W + w;
            const int64_t j = (((c.small[0] == 1 ? 0 : n) * c.small[1] + (c.small[1] == 1 ? 0 : ch)) * c.small[2] +
                               (c.small[2] == 1 ? 0 : h)) * c.small[3] + (c.small[3] == 1 ? 0 : w);
            expect[size_t(j)] += double(dy.data[size_t(i)]) * x.data[size_t(i)];
          }
    test::expect_close(r.grads[1], expect, 1e-3, 1e-5, c.full.str() + " -> " + c.small.str());
  }
}

// Sums within one invocation's length add the terms one by one in index order: the float sum.
TEST(Elementwise, ShortBroadcastGradientsAreTheSequentialFloatSum) {
  for (const Shape& full : {Shape{2, 1, 16, 256}, Shape{2, 1, 16, 255}}) {
    HostTensor x = random_tensor(full, 51, 0.5f, 2.0f), s = random_tensor(Shape{1, 1, 1, 1}, 52, 0.5f, 2.0f);
    HostTensor dy = random_tensor(full, 53);
    auto r = test::run_op({x, s}, [](Graph& g, const std::vector<Tensor>& in) { return ops::binary(g, ops::Binary::Mul, in[0], in[1]); },
                          &dy.data);
    float sum = 0.0f;
    for (size_t i = 0; i < x.data.size(); ++i) sum += dy.data[i] * x.data[i];
    EXPECT_EQ(float(r.grads[1][0]), sum) << full.str();
  }
}

}  // namespace epc
