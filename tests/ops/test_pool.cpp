// avg_pool2d (count_include_pad = False): forward vs the CPU reference, backward vs finite
// differences of the double reference, bitwise replay and bad inputs.
#include <gtest/gtest.h>

#include "engine/error.hpp"
#include "engine/ops/pool.hpp"
#include "tests/reference/pool_ref.hpp"
#include "tests/support/op_harness.hpp"
#include "tests/support/test_env.hpp"

namespace epc {
namespace {

using test::HostTensor;
using test::random_tensor;

struct PoolCase {
  Shape in;
  int k, s, p;
};
// SSIM's 3x3 stride 1 (padded: border windows count only their in-image part), the network's
// 2x2 stride 2, odd sizes that leave a remainder, wide kernels, outputs whose width is and
// is not a multiple of 4, batch > 1, channels not multiples of 4.
const PoolCase kCases[] = {
    {Shape{2, 3, 7, 9}, 3, 1, 1}, {Shape{1, 5, 8, 16}, 2, 2, 0}, {Shape{3, 2, 9, 11}, 3, 2, 1},
    {Shape{1, 1, 5, 6}, 5, 1, 2}, {Shape{2, 3, 6, 7}, 3, 3, 0},  {Shape{1, 2, 4, 9}, 4, 1, 2},
};

std::vector<double> pool_ref(const std::vector<double>& x, const PoolCase& c) {
  return ref::avg_pool2d<double>(x, c.in[0] * c.in[1], c.in[2], c.in[3], c.k, c.s, c.p);
}
test::DeviceOp pool_op(const PoolCase& c) {
  return [=](Graph& g, const std::vector<Tensor>& in) { return ops::avg_pool2d(g, in[0], c.k, c.s, c.p); };
}
std::string desc(const PoolCase& c) {
  return c.in.str() + " k" + std::to_string(c.k) + " s" + std::to_string(c.s) + " p" + std::to_string(c.p);
}

TEST(AvgPool, ForwardMatchesReference) {
  for (const auto& c : kCases) {
    HostTensor x = random_tensor(c.in, 1);
    auto r = test::run_op({x}, pool_op(c));
    EXPECT_EQ(r.shape, (Shape{c.in[0], c.in[1], (c.in[2] + 2 * c.p - c.k) / c.s + 1, (c.in[3] + 2 * c.p - c.k) / c.s + 1}));
    // A float sum of <= 25 values in [-1, 1] and one division: 1e-6.
    test::expect_close(r.output, pool_ref(test::to_double(x.data), c), 1e-6, 1e-6, "avg_pool2d " + desc(c));
  }
}

TEST(AvgPool, BordersCountOnlyInImageElements) {
  // 3x3, stride 1, padding 1 on a constant image: every output is the constant (with
  // count_include_pad = True the corners would be 4/9 of it).
  HostTensor x{Shape{1, 1, 4, 5}, std::vector<float>(20, 2.5f)};
  auto r = test::run_op({x}, pool_op({Shape{1, 1, 4, 5}, 3, 1, 1}));
  test::expect_close(r.output, std::vector<double>(20, 2.5), 1e-6, 0, "constant image");
}

TEST(AvgPool, BackwardMatchesFiniteDifferences) {
  // Linear: central differences exact up to rounding; the device sums <= k^2 / s^2 terms.
  for (const auto& c : kCases) {
    HostTensor x = random_tensor(c.in, 2);
    const int64_t OH = (c.in[2] + 2 * c.p - c.k) / c.s + 1, OW = (c.in[3] + 2 * c.p - c.k) / c.s + 1;
    HostTensor dy = random_tensor(Shape{c.in[0], c.in[1], OH, OW}, 3);
    auto r = test::run_op({x}, pool_op(c), &dy.data);
    auto fd = test::finite_difference([&](const std::vector<std::vector<double>>& in) { return pool_ref(in[0], c); },
                                      {x}, 0, dy.data);
    test::expect_close(r.grads[0], fd, 1e-5, 1e-5, "avg_pool2d grad " + desc(c));
  }
}

TEST(AvgPool, ReplaysAreBitwiseIdentical) {
  const PoolCase c{Shape{2, 3, 9, 10}, 3, 1, 1};
  HostTensor x = random_tensor(c.in, 4);
  HostTensor dy = random_tensor(Shape{2, 3, 9, 10}, 5);
  test::expect_bitwise_replay({x}, pool_op(c), &dy.data, "avg_pool2d");
}

TEST(AvgPool, BadInputsThrowAndRecordNothing) {
  Graph g(test::ctx());
  Tensor x = g.input(Shape{2, 3, 4, 6}, "x");
  Tensor r3 = g.input(Shape{3, 4, 6}, "r3");
  Tensor big = g.input(Shape{1, 1, 140, 140}, "big");
  const size_t before = g.rec().command_count();
  auto expect_error = [&](int k, int s, int p, const Tensor& t, const std::string& shape) {
    try {
      ops::avg_pool2d(g, t, k, s, p);
      ADD_FAILURE() << "accepted k" << k << " s" << s << " p" << p;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("avg_pool2d"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(shape), std::string::npos) << e.what();
    }
  };
  expect_error(7, 1, 1, x, "[2, 3, 4, 6]");  // kernel larger than the padded input (4 + 2)
  expect_error(3, 1, 2, x, "[2, 3, 4, 6]");  // padding above kernel / 2
  expect_error(3, 0, 1, x, "[2, 3, 4, 6]");  // stride 0
  expect_error(0, 1, 0, x, "[2, 3, 4, 6]");  // kernel 0
  expect_error(2, 2, 0, r3, "[3, 4, 6]");    // rank 3
  // Past what one invocation may loop over (lavapipe's loop limit): k = 129 at stride 1.
  expect_error(129, 1, 0, big, "[1, 1, 140, 140]");
  EXPECT_THROW(ops::avg_pool2d(g, Tensor(), 2, 2, 0), Error);
  EXPECT_EQ(g.rec().command_count(), before);
  EXPECT_FALSE(g.rec().poisoned());
}

}  // namespace
}  // namespace epc
