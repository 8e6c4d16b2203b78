// resize_bilinear / resize_nearest: forward vs the CPU reference (PyTorch's index rules, up
// and down, including non-integer ratios), backward vs finite differences of the double
// reference, bitwise replay and bad inputs.
#include <gtest/gtest.h>

#include "engine/error.hpp"
#include "engine/ops/resize.hpp"
#include "tests/reference/resize_ref.hpp"
#include "tests/support/kernel_variants.hpp"
#include "tests/support/op_harness.hpp"
#include "tests/support/test_env.hpp"

namespace epc {
namespace {

using test::HostTensor;
using test::random_tensor;

struct ResizeCase {
  Shape in;
  int64_t H2, W2;
};
// Up 2x, down 2x, odd non-integer ratios both ways, mixed (up in one axis, down in the
// other), identity, to 1x1, outputs whose width is and is not a multiple of 4.
const ResizeCase kCases[] = {
    {Shape{2, 3, 5, 7}, 10, 14}, {Shape{1, 2, 8, 12}, 4, 6}, {Shape{3, 1, 7, 9}, 5, 13}, {Shape{1, 5, 6, 5}, 11, 3},
    {Shape{2, 2, 4, 4}, 4, 4},   {Shape{1, 3, 5, 6}, 1, 1},   {Shape{1, 1, 3, 2}, 9, 8},
};

std::vector<double> resize_ref(bool bilinear, const std::vector<double>& x, const ResizeCase& c) {
  const int64_t P = c.in[0] * c.in[1];
  return bilinear ? ref::resize_bilinear<double>(x, P, c.in[2], c.in[3], c.H2, c.W2)
                  : ref::resize_nearest<double>(x, P, c.in[2], c.in[3], c.H2, c.W2);
}

test::DeviceOp resize_op(bool bilinear, int64_t H2, int64_t W2) {
  return [=](Graph& g, const std::vector<Tensor>& in) {
    return bilinear ? ops::resize_bilinear(g, in[0], H2, W2) : ops::resize_nearest(g, in[0], H2, W2);
  };
}

TEST(Resize, ForwardMatchesReference) {
  for (bool bilinear : {true, false})
    for (const auto& c : kCases) {
      HostTensor x = random_tensor(c.in, 1);
      auto r = test::run_op({x}, resize_op(bilinear, c.H2, c.W2));
      EXPECT_EQ(r.shape, (Shape{c.in[0], c.in[1], c.H2, c.W2}));
      const std::string what = std::string(bilinear ? "bilinear " : "nearest ") + c.in.str() + " -> " +
                               std::to_string(c.H2) + "x" + std::to_string(c.W2);
      // Nearest copies (exact); bilinear: three float lerps of values in [-1, 1] (a few ulp),
      // with the weights computed in float exactly as PyTorch (the reference mirrors it).
      test::expect_close(r.output, resize_ref(bilinear, test::to_double(x.data), c), bilinear ? 1e-6 : 0.0,
                         bilinear ? 1e-6 : 0.0, what);
    }
}

TEST(Resize, MatchesPyTorchOnKnownValues) {
  // F.interpolate(torch.arange(4.).view(1,1,1,4), size=(1,8), mode='bilinear',
  // align_corners=False) = [0, .25, .75, 1.25, 1.75, 2.25, 2.75, 3]; mode='nearest' to
  // size 6 = [0, 0, 1, 2, 2, 3]; bilinear down 4 -> 3 (scale 4/3): [0.1667, 1.5, 2.8333].
  HostTensor x{Shape{1, 1, 1, 4}, {0, 1, 2, 3}};
  auto up = test::run_op({x}, resize_op(true, 1, 8));
  test::expect_close(up.output, {0, .25, .75, 1.25, 1.75, 2.25, 2.75, 3}, 1e-6, 0, "bilinear 4 -> 8");
  auto near = test::run_op({x}, resize_op(false, 1, 6));
  test::expect_close(near.output, {0, 0, 1, 2, 2, 3}, 0, 0, "nearest 4 -> 6");
  auto down = test::run_op({x}, resize_op(true, 1, 3));
  test::expect_close(down.output, {1.0 / 6.0, 1.5, 17.0 / 6.0}, 1e-6, 0, "bilinear 4 -> 3");
}

TEST(Resize, BackwardMatchesFiniteDifferences) {
  // Linear in x: central differences are exact up to rounding. The device gradient is a
  // fixed-order sum of at most ~(2/scale + 1)^2 float products: 1e-5.
  for (bool bilinear : {true, false})
    for (const auto& c : {ResizeCase{Shape{2, 2, 5, 7}, 11, 16}, ResizeCase{Shape{1, 3, 9, 8}, 4, 3},
                          ResizeCase{Shape{1, 2, 4, 6}, 8, 12}, ResizeCase{Shape{1, 1, 6, 6}, 6, 6}}) {
      HostTensor x = random_tensor(c.in, 2);
      HostTensor dy = random_tensor(Shape{c.in[0], c.in[1], c.H2, c.W2}, 3);
      auto r = test::run_op({x}, resize_op(bilinear, c.H2, c.W2), &dy.data);
      auto fd = test::finite_difference(
          [&](const std::vector<std::vector<double>>& in) { return resize_ref(bilinear, in[0], c); }, {x}, 0, dy.data);
      test::expect_close(r.grads[0], fd, 1e-5, 1e-5,
                         std::string(bilinear ? "bilinear grad " : "nearest grad ") + c.in.str() + " -> " +
                             std::to_string(c.H2) + "x" + std::to_string(c.W2));
    }
}

TEST(Resize, ReplaysAreBitwiseIdentical) {
  HostTensor x = random_tensor(Shape{2, 3, 7, 9}, 4);
  HostTensor dy = random_tensor(Shape{2, 3, 13, 5}, 5);
  test::expect_bitwise_replay({x}, resize_op(true, 13, 5), &dy.data, "resize_bilinear");
  test::expect_bitwise_replay({x}, resize_op(false, 13, 5), &dy.data, "resize_nearest");
}

// The texel-buffer kernels (lavapipe's default) and their storage-buffer twins give the same
// bits, both modes, up and down, forward and backward; 378 floats take no RGBA32F view.
TEST(Resize, TexelAndStorageBufferPathsAgreeBitwise) {
  if (!test::supports_variant(KernelVariant::Lanes8)) GTEST_SKIP() << "no lanes8 on this device";
  for (const Shape& s : {Shape{2, 3, 8, 12}, Shape{2, 3, 7, 9}})
    for (const auto& [H2, W2] : {std::pair<int64_t, int64_t>{13, 8}, {4, 4}})
      for (const bool bilinear : {true, false}) {
        HostTensor x = random_tensor(s, 6), dy = random_tensor(Shape{s[0], s[1], H2, W2}, 7);
        const std::string what = std::string(bilinear ? "bilinear " : "nearest ") + s.str() + " -> " +
                                 std::to_string(H2) + "x" + std::to_string(W2);
        test::expect_texel_inputs_agree({x}, resize_op(bilinear, H2, W2), &dy.data, "resize_texel", s.numel() % 4 == 0,
                                        what);
        test::expect_texel_inputs_agree({x}, resize_op(bilinear, H2, W2), &dy.data, "resize_bwd_texel", true, what);
      }
}

TEST(Resize, BadInputsThrowAndRecordNothing) {
  Graph g(test::ctx());
  Tensor x = g.input(Shape{2, 3, 8, 8}, "x");
  Tensor r3 = g.input(Shape{3, 8, 8}, "r3");
  Tensor p = g.input(Shape{1, 1, 2, 2}, "p"), q = g.input(Shape{1, 1, 2, 2}, "q");
  p.set_requires_grad(true);
  const size_t before = g.rec().command_count();
  for (bool bilinear : {true, false}) {
    const std::string name = bilinear ? "resize_bilinear" : "resize_nearest";
    auto run = [&](const Tensor& t, int64_t h, int64_t w) {
      return bilinear ? ops::resize_bilinear(g, t, h, w) : ops::resize_nearest(g, t, h, w);
    };
    for (auto [h, w] : {std::pair<int64_t, int64_t>{0, 4}, {4, 0}, {-1, 3}}) {
      try {
        run(x, h, w);
        ADD_FAILURE() << name << " accepted " << h << "x" << w;
      } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("[2, 3, 8, 8]"), std::string::npos) << e.what();
      }
    }
    EXPECT_THROW(run(r3, 4, 4), Error);
    EXPECT_THROW(run(Tensor(), 4, 4), Error);
  }
  // A gradient that would gather over more outputs per invocation than lavapipe's loop limit
  // lets it (x64 bilinear): refused; the same resize without a gradient is fine.
  try {
    ops::resize_bilinear(g, p, 128, 128);
    ADD_FAILURE() << "accepted the gradient of a x64 upsampling";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("resize in steps"), std::string::npos) << e.what();
  }
  EXPECT_EQ(g.rec().command_count(), before);
  EXPECT_NO_THROW(ops::resize_bilinear(g, q, 128, 128));
  EXPECT_FALSE(g.rec().poisoned());
}

}  // namespace
}  // namespace epc
