// conv2d's Winograd passes (engine/ops/conv2d_winograd.*; the tests force the tile size with
// EPC_CONV_WINOGRAD=2|4, the default takes F(4x4) only on large planes):
// forward (bias, activation, accumulation), input gradient and weight gradient (accumulation)
// against the double-precision CPU reference, for both tile sizes, on shapes with tile and
// channel-block tails and paddings 0-2.
//
// Tolerance: the transforms scale the terms before they are summed (B^T of F(4x4, 3x3) has
// entries up to 5, G down to 1/24, A^T up to 8), so the rounding error grows beyond the direct
// sum's (tests/ops/test_conv2d.cpp; Lavin & Gray 2016 measure the same growth with the tile
// size). The allowance is the direct tolerance times 4 (M = 2) or 40 (M = 4); an indexing
// mistake still changes outputs by O(1).
#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <ostream>
#include <string>

#include "engine/kernel.hpp"
#include "engine/kernel_variant.hpp"
#include "engine/ops/conv2d.hpp"
#include "tests/reference/conv2d_ref.hpp"
#include "tests/support/op_harness.hpp"
#include "tests/support/test_env.hpp"

namespace epc::test {
namespace {

using ops::Conv2dParams;
using ops::detail::Conv2dPass;
using ops::detail::Conv2dPassArgs;

struct WinoCase {
  const char* name;
  int64_t N, C, H, W, OC, pad;
  ref::ConvGeometry geometry() const {
    ref::ConvGeometry g;
    g.N = N; g.C = C; g.H = H; g.W = W; g.OC = OC; g.KH = 3; g.KW = 3;
    g.SH = 1; g.SW = 1; g.PH = pad; g.PW = pad; g.DH = 1; g.DW = 1;
    return g;
  }
  Conv2dParams params() const { return {1, 1, int(pad), int(pad), 1, 1}; }
  Shape x() const { return Shape{N, C, H, W}; }
  Shape w() const { return Shape{OC, C, 3, 3}; }
  Shape y() const { const auto g = geometry(); return Shape{N, OC, g.OH(), g.OW()}; }
};

std::ostream& operator<<(std::ostream& os, const WinoCase& c) { return os << c.name; }

const WinoCase kCases[] = {
    {"tails_5to6", 2, 5, 7, 9, 6, 1},        // odd sizes: partial tiles; OC 6 in a block of 4 (+2 zero)
    {"wide_20to19", 1, 20, 10, 13, 19, 1},   // channel blocks of 8 with a tail
    {"pad0_3to8", 2, 3, 9, 11, 8, 0},
    {"pad2_4to5", 1, 4, 6, 6, 5, 2},
    {"many_tiles_16to32", 3, 16, 16, 24, 32, 1},  // tiles across images, quads across rows
    {"rows_6to8", 2, 6, 8, 32, 8, 1},        // W % 4 == 0, tile rows of 4-multiples: the row-segment input transform
    {"rows_pad2_3to4", 1, 3, 5, 12, 4, 2},   // OW 14: F(4x4) forward only (7 tiles a row for F(2x2), dy rows of 14)
};

// Sets EPC_CONV_WINOGRAD for the scope (record time reads it).
struct ScopedWinograd {
  explicit ScopedWinograd(int m) { setenv("EPC_CONV_WINOGRAD", std::to_string(m).c_str(), 1); }
  ~ScopedWinograd() { unsetenv("EPC_CONV_WINOGRAD"); }
};

std::vector<float> run_pass(const WinoCase& k, Conv2dPass pass, const std::vector<const HostTensor*>& ins,
                            const Shape& out_shape, const std::vector<float>* init) {
  Graph g(ctx());
  Conv2dPassArgs a;
  auto in = [&](const HostTensor* h, const char* name) {
    if (!h) return Tensor();
    Tensor t = g.input(h->shape, name);
    g.set_input(t, h->data);
    return t;
  };
  if (pass == Conv2dPass::Forward) {
    a.x = in(ins[0], "x");
    a.w = in(ins[1], "w");
    a.b = in(ins[2], "b");
  } else if (pass == Conv2dPass::BackwardData) {
    a.dy = in(ins[0], "dy");
    a.w = in(ins[1], "w");
  } else {
    a.dy = in(ins[0], "dy");
    a.x = in(ins[1], "x");
  }
  a.out = g.input(out_shape, "out");
  a.accumulate = init != nullptr;
  if (init) g.set_input(a.out, *init);
  ops::detail::conv2d_pass(g, pass, k.x(), k.w(), k.params(), a);
  g.fetch(a.out);
  g.run();
  return g.read(a.out);
}

std::vector<double> plus(std::vector<double> a, const std::vector<float>& b) {
  for (size_t i = 0; i < a.size(); ++i) a[i] += b[i];
  return a;
}

double tolerance(int m, int64_t terms) { return (m == 2 ? 4.0 : 40.0) * (1e-6 + 4e-7 * double(terms)); }

class Conv2dWinograd : public ::testing::TestWithParam<std::tuple<WinoCase, int>> {};

TEST_P(Conv2dWinograd, ForwardAndInputGradientMatchReference) {
  const auto& [k, m] = GetParam();
  const auto geo = k.geometry();
  const HostTensor x = random_tensor(k.x(), 61), w = random_tensor(k.w(), 62), b = random_tensor(Shape{k.OC}, 63);
  const HostTensor dy = random_tensor(k.y(), 64);
  const HostTensor base_y = random_tensor(k.y(), 65), base_x = random_tensor(k.x(), 66);
  const auto xd = to_double(x.data), wd = to_double(w.data), bd = to_double(b.data), dyd = to_double(dy.data);
  const auto want_y = ref::conv2d_forward<double>(geo, xd, wd, &bd);
  const auto want_dx = ref::conv2d_backward_data<double>(geo, dyd, wd);
  const std::string tag = std::string(k.name) + " F(" + std::to_string(m) + "x" + std::to_string(m) + ")";

  KernelCache& kc = ctx().kernels();
  const size_t before = kc.requests("conv2d_winograd_gemm");
  ScopedWinograd use(m);
  expect_close(run_pass(k, Conv2dPass::Forward, {&x, &w, &b}, k.y(), nullptr), want_y,
               tolerance(m, k.C * 9), 1e-5, tag + " y");
  expect_close(run_pass(k, Conv2dPass::Forward, {&x, &w, &b}, k.y(), &base_y.data), plus(want_y, base_y.data),
               tolerance(m, k.C * 9), 1e-5, tag + " y accumulate");
  expect_close(run_pass(k, Conv2dPass::BackwardData, {&dy, &w}, k.x(), nullptr), want_dx,
               tolerance(m, k.OC * 9), 1e-5, tag + " dx");
  expect_close(run_pass(k, Conv2dPass::BackwardData, {&dy, &w}, k.x(), &base_x.data), plus(want_dx, base_x.data),
               tolerance(m, k.OC * 9), 1e-5, tag + " dx accumulate");
  EXPECT_GE(kc.requests("conv2d_winograd_gemm"), before + 4) << tag << ": the Winograd passes were not taken";
}

// The weight gradient sums over every output pixel of every image: N OH OW terms per weight.
TEST_P(Conv2dWinograd, WeightGradientMatchesReference) {
  const auto& [k, m] = GetParam();
  const auto geo = k.geometry();
  const HostTensor x = random_tensor(k.x(), 67), dy = random_tensor(k.y(), 68), base_w = random_tensor(k.w(), 69);
  const auto want = ref::conv2d_backward_weight<double>(geo, to_double(dy.data), to_double(x.data));
  const std::string tag = std::string(k.name) + " F(" + std::to_string(m) + "x" + std::to_string(m) + ")";
  KernelCache& kc = ctx().kernels();
  const size_t before = kc.requests("conv2d_winograd_wgrad_gemm");
  ScopedWinograd use(m);
  const int64_t terms = k.N * geo.OH() * geo.OW();
  expect_close(run_pass(k, Conv2dPass::BackwardWeight, {&dy, &x}, k.w(), nullptr), want, tolerance(m, terms), 1e-5,
               tag + " dw");
  expect_close(run_pass(k, Conv2dPass::BackwardWeight, {&dy, &x}, k.w(), &base_w.data), plus(want, base_w.data),
               tolerance(m, terms), 1e-5, tag + " dw accumulate");
  EXPECT_GE(kc.requests("conv2d_winograd_wgrad_gemm"), before + 2) << tag << ": the Winograd passes were not taken";
}

// In a recorded conv2d with gradients the weight gradient reads the forward's input transform
// instead of making its own: two input transforms (x for the forward, dy for the input
// gradient), not three, and the gradients still match the reference.
TEST(Conv2dWinogradWeightGradient, ReadsTheForwardInputTransform) {
  const WinoCase k{"reuse_8to12", 2, 8, 9, 16, 12, 1};
  const auto geo = k.geometry();
  const HostTensor x = random_tensor(k.x(), 101), w = random_tensor(k.w(), 102), b = random_tensor(Shape{k.OC}, 103);
  const HostTensor dy = random_tensor(k.y(), 104);
  KernelCache& kc = ctx().kernels();
  auto transforms = [&] { return kc.requests("conv2d_winograd_input") + kc.requests("conv2d_winograd_input_rows"); };
  const size_t before = transforms(), gemm_before = kc.requests("conv2d_winograd_wgrad_gemm");
  ScopedWinograd use(4);
  const OpResult r = run_op({x, w, b}, [&](Graph& g, const std::vector<Tensor>& in) {
    return ops::conv2d(g, in[0], in[1], in[2], k.params());
  }, &dy.data);
  EXPECT_EQ(transforms(), before + 2) << "the weight gradient transformed x again";
  EXPECT_EQ(kc.requests("conv2d_winograd_wgrad_gemm"), gemm_before + 1);
  const int64_t terms = k.N * geo.OH() * geo.OW();
  expect_close(r.grads[1], ref::conv2d_backward_weight<double>(geo, to_double(dy.data), to_double(x.data)),
               tolerance(4, terms), 1e-5, "dw");
  expect_close(r.grads[0], ref::conv2d_backward_data<double>(geo, to_double(dy.data), to_double(w.data)),
               tolerance(4, k.OC * 9), 1e-5, "dx");
}

// The row-segment input transform (whole tile quads per tile row, rows of 4-multiples) reads
// the same values as the per-tap one and transforms them alike: the same output bits.
TEST(Conv2dWinogradInput, RowSegmentsAndTapsAgreeBitwise) {
  for (const WinoCase& k : {kCases[5], kCases[6]})
    for (int m : {2, 4}) {
      if (k.pad == 2 && m == 2) continue;
      ScopedWinograd use(m);
      const HostTensor x = random_tensor(k.x(), 81), w = random_tensor(k.w(), 82), b = random_tensor(Shape{k.OC}, 83);
      const HostTensor dy = random_tensor(k.y(), 84);
      KernelCache& kc = ctx().kernels();
      const size_t before = kc.requests("conv2d_winograd_input_rows");
      const auto y_rows = run_pass(k, Conv2dPass::Forward, {&x, &w, &b}, k.y(), nullptr);
      const auto dx_rows = run_pass(k, Conv2dPass::BackwardData, {&dy, &w}, k.x(), nullptr);
      EXPECT_GT(kc.requests("conv2d_winograd_input_rows"), before) << k.name << ": the row-segment kernel was not taken";
      const size_t taps_before = kc.requests("conv2d_winograd_input");
      setenv("EPC_WINOGRAD_TAPS", "1", 1);
      const auto y_taps = run_pass(k, Conv2dPass::Forward, {&x, &w, &b}, k.y(), nullptr);
      const auto dx_taps = run_pass(k, Conv2dPass::BackwardData, {&dy, &w}, k.x(), nullptr);
      unsetenv("EPC_WINOGRAD_TAPS");
      EXPECT_GE(kc.requests("conv2d_winograd_input"), taps_before + 2) << k.name << ": the per-tap kernel was not taken";
      const std::string tag = std::string(k.name) + " F(" + std::to_string(m) + "x" + std::to_string(m) + ")";
      ASSERT_EQ(y_rows.size(), y_taps.size());
      EXPECT_EQ(std::memcmp(y_rows.data(), y_taps.data(), y_rows.size() * sizeof(float)), 0) << tag << " y";
      ASSERT_EQ(dx_rows.size(), dx_taps.size());
      EXPECT_EQ(std::memcmp(dx_rows.data(), dx_taps.data(), dx_rows.size() * sizeof(float)), 0) << tag << " dx";
    }
}

// By default F(4x4) serves lanes8 passes of 32x64 planes and more with 24 channels or more on
// both sides, and nothing else; EPC_CONV_WINOGRAD=0 turns it off.
TEST(Conv2dWinogradPolicy, TakenForLargePlanesOnlyAndSwitchedOffByZero) {
  unsetenv("EPC_CONV_WINOGRAD");
  const bool lanes8 = ctx().kernel_variant() == KernelVariant::Lanes8;
  auto taken = [](const WinoCase& k) {
    KernelCache& kc = ctx().kernels();
    const size_t before = kc.requests("conv2d_winograd_gemm");
    const HostTensor x = random_tensor(k.x(), 91), w = random_tensor(k.w(), 92);
    run_pass(k, Conv2dPass::Forward, {&x, &w, nullptr}, k.y(), nullptr);
    return kc.requests("conv2d_winograd_gemm") > before;
  };
  const WinoCase large{"large_24to24", 1, 24, 32, 64, 24, 1}, narrow{"narrow_24to16", 1, 24, 32, 64, 16, 1},
      small{"small_32to32", 1, 32, 16, 32, 32, 1};
  EXPECT_EQ(taken(large), lanes8);
  EXPECT_FALSE(taken(narrow));
  EXPECT_FALSE(taken(small));
  setenv("EPC_CONV_WINOGRAD", "0", 1);
  EXPECT_FALSE(taken(large));
  unsetenv("EPC_CONV_WINOGRAD");
}

// The fused activation is applied after the bias, on the transformed sum.
TEST(Conv2dWinogradActivation, LeakyReluMatchesReference) {
  const WinoCase k = kCases[1];
  const HostTensor x = random_tensor(k.x(), 71), w = random_tensor(k.w(), 72), b = random_tensor(Shape{k.OC}, 73);
  const auto xd = to_double(x.data), wd = to_double(w.data), bd = to_double(b.data);
  auto want = ref::conv2d_forward<double>(k.geometry(), xd, wd, &bd);
  for (double& v : want) v = v > 0 ? v : 0.1 * v;
  for (int m : {2, 4}) {
    ScopedWinograd use(m);
    const OpResult r = run_op({x, w, b}, [&](Graph& g, const std::vector<Tensor>& in) {
      return ops::conv2d_leaky_relu(g, in[0], in[1], in[2], k.params(), 0.1f);
    });
    expect_close(r.output, want, tolerance(m, k.C * 9), 1e-5, "leaky F(" + std::to_string(m) + ")");
  }
}

INSTANTIATE_TEST_SUITE_P(Shapes, Conv2dWinograd, ::testing::Combine(::testing::ValuesIn(kCases), ::testing::Values(2, 4)),
                         [](const auto& i) {
                           return std::string(std::get<0>(i.param).name) + "_F" + std::to_string(std::get<1>(i.param));
                         });

}  // namespace
}  // namespace epc::test
