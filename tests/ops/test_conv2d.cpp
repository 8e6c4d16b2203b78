// conv2d: forward against the CPU reference on many geometries, gradients against central
// finite differences of the double-precision reference, every backward kernel against the
// analytic reference, gradient accumulation, bitwise repeatability and profiler costs, each
// under every kernel variant the device supports (lanes8, tiled, generic on lavapipe;
// tests/support/kernel_variants.hpp), with shapes that reach each variant's tiles and tails;
// and the errors for bad shapes.
//
// Tolerances. Inputs and weights are uniform in [-1, 1]; an output is a sum of K products
// (K = C*KH*KW for the forward pass, OC*KH*KW for the input gradient, N*OH*OW for the weight
// and bias gradients) accumulated in fp32 in an order that differs from the reference's.
// With random signs the partial sums stay around sqrt(K) in size, so the rounding error of
// the sum is about sqrt(K) * sqrt(K) * 2^-24 = K * 6e-8. The tests allow
// atol = 1e-6 + 4e-7 * K (and rtol 1e-5): several times that (the worst error observed over
// this file is 2.7e-5, for K = 576, against an allowance of 2.3e-4), yet any indexing
// mistake (a wrong tap, channel or pixel) changes an output by O(1) and fails.
// The finite differences are of the double reference, and conv2d is linear in each of its
// arguments, so the central difference is exact up to double rounding (~1e-16 / h = 1e-11):
// the same tolerances apply to the gradients.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <iterator>

#include "engine/context.hpp"
#include "engine/error.hpp"
#include "engine/kernel.hpp"
#include "engine/ops/conv2d.hpp"
#include "engine/ops/elementwise.hpp"
#include "engine/ops/reduce.hpp"
#include "tests/reference/conv2d_ref.hpp"
#include "tests/support/kernel_variants.hpp"
#include "tests/support/op_harness.hpp"
#include "tests/support/test_env.hpp"

namespace epc::test {
namespace {

using ops::Conv2dParams;
using ops::detail::Conv2dPass;
using ops::detail::Conv2dPassArgs;

struct Case {
  const char* name;
  int64_t N, C, H, W, OC, KH, KW;
  Conv2dParams p;
  bool bias = true;
  bool accumulate_fast = false;  // also test the accumulating lanes8 kernel (a pipeline of its own)

  ref::ConvGeometry geometry() const {
    ref::ConvGeometry g;
    g.N = N; g.C = C; g.H = H; g.W = W; g.OC = OC; g.KH = KH; g.KW = KW;
    g.SH = p.stride_h; g.SW = p.stride_w; g.PH = p.pad_h; g.PW = p.pad_w; g.DH = p.dilation_h; g.DW = p.dilation_w;
    return g;
  }
  Shape x_shape() const { return Shape{N, C, H, W}; }
  Shape w_shape() const { return Shape{OC, C, KH, KW}; }
  Shape y_shape() const { const auto g = geometry(); return Shape{N, OC, g.OH(), g.OW()}; }
};

std::ostream& operator<<(std::ostream& os, const Case& c) { return os << c.name; }
std::string case_name(const ::testing::TestParamInfo<Case>& i) { return i.param.name; }

Conv2dParams params(int sh, int sw, int ph, int pw, int dh = 1, int dw = 1) { return {sh, sw, ph, pw, dh, dw}; }

double tol(int64_t terms) { return 1e-6 + 4e-7 * double(terms); }

std::string variant(Conv2dPass pass, const Case& k) {
  return ops::detail::conv2d_variant(ctx(), pass, k.x_shape(), k.w_shape(), k.p);
}

bool supports(KernelVariant v) {
  for (KernelVariant s : kernel_variants())
    if (s == v) return true;
  return false;
}

// Records one pass through ops::detail::conv2d_pass (under the current kernel variant) and
// returns `out` after one run; `out` starts as `init` (for accumulation) when given.
std::vector<float> run_pass(const Case& k, Conv2dPass pass, const HostTensor* x, const HostTensor* w,
                            const HostTensor* b, const HostTensor* dy, const Shape& out_shape,
                            const std::vector<float>* init = nullptr, size_t* dispatches = nullptr) {
  Graph g(ctx());
  Conv2dPassArgs a;
  auto in = [&](const HostTensor* h, const char* name) {
    if (!h) return Tensor();
    Tensor t = g.input(h->shape, name);
    g.set_input(t, h->data);
    return t;
  };
  a.x = in(x, "x");
  a.w = in(w, "w");
  a.b = in(b, "b");
  a.dy = in(dy, "dy");
  a.out = g.input(out_shape, "out");
  a.accumulate = init != nullptr;
  if (init) g.set_input(a.out, *init);
  ops::detail::conv2d_pass(g, pass, k.x_shape(), k.w_shape(), k.p, a);
  g.fetch(a.out);
  g.run();
  if (dispatches) *dispatches = g.rec().dispatch_count();
  return g.read(a.out);
}

// The lanes8 kernels bake accumulation into a specialization constant (a pipeline per shape
// and flag); the tiled and generic kernels take it as a push-constant flag.
bool test_accumulate(KernelVariant v, const Case& k) { return v != KernelVariant::Lanes8 || k.accumulate_fast; }

// ---- forward ---------------------------------------------------------------------------

const Case kForwardCases[] = {
    {"odd_7x5_3to5_k3", 1, 3, 7, 5, 5, 3, 3, params(1, 1, 1, 1), true, true},
    {"batch3_1x1", 3, 5, 6, 9, 7, 1, 1, params(1, 1, 0, 0), false},
    {"k7_stride2_pad3", 2, 3, 13, 19, 10, 7, 7, params(2, 2, 3, 3)},
    {"dilation2_pad2", 2, 4, 9, 11, 9, 3, 3, params(1, 1, 2, 2, 2, 2)},
    {"nonsquare_2x5_mixed", 1, 3, 8, 12, 6, 2, 5, params(2, 1, 0, 2, 1, 2)},
    {"pad0_valid", 1, 2, 9, 9, 3, 3, 3, params(1, 1, 0, 0), false},
    {"kernel_fills_padded_input", 2, 3, 3, 3, 4, 5, 5, params(1, 1, 1, 1)},
    {"stride3", 1, 4, 10, 14, 8, 3, 3, params(3, 3, 1, 1)},
    {"fast_64to64_3x3", 1, 64, 6, 40, 64, 3, 3, params(1, 1, 1, 1)},
    {"fast_channel_tails", 2, 11, 5, 21, 19, 3, 3, params(1, 1, 1, 1), false, true},
    {"fast_wide_tail_1x1", 1, 16, 4, 37, 24, 1, 1, params(1, 1, 0, 0)},
    {"fast_k7s2_3to32", 1, 3, 16, 40, 32, 7, 7, params(2, 2, 3, 3)},
    {"single_row", 2, 6, 1, 30, 10, 1, 3, params(1, 1, 0, 1), false},
    {"fast_dilation8", 1, 8, 18, 21, 8, 3, 3, params(1, 1, 8, 8, 8, 8)},  // FlowNet's context network
    // Tiled tiles and tails: M = OC (tiles of 8..128 rows), N = pixels, K = C*KH*KW (steps of 8).
    {"tails_81to115_k3", 1, 81, 5, 7, 115, 3, 3, params(1, 1, 1, 1)},  // M 115 of 128, K 729, N 35 of 64
    {"tails_115to70_1x1", 2, 115, 6, 11, 70, 1, 1, params(1, 1, 0, 0)},  // K 115, N 132 = 128 + 4
    {"wide_13ch_two_col_tiles", 2, 9, 10, 17, 13, 3, 3, params(1, 1, 1, 1), false},  // bm16 bn256: 2 columns per invocation
    {"k7s2_3to8", 1, 3, 16, 20, 8, 7, 7, params(2, 2, 3, 3)},  // the networks' first layer, bm8
    {"oc40_k5_stride2_dil2", 1, 6, 13, 15, 40, 5, 5, params(2, 2, 4, 4, 2, 2)},
    // lanes8 with <= 4 output channels: conv2d_pixel_lanes (columns on the lanes, 8 apart).
    {"pixel_oc2_3x3_tails", 2, 5, 11, 37, 2, 3, 3, params(1, 1, 1, 1), true, true},
    {"pixel_oc4_k7s2", 1, 9, 20, 44, 4, 7, 7, params(2, 2, 3, 3)},
    {"pixel_oc3_dilation4", 1, 6, 13, 19, 3, 3, 3, params(1, 1, 4, 4, 4, 4), false},
    {"pixel_oc1_narrow", 3, 4, 3, 5, 1, 3, 3, params(1, 1, 1, 1)},
    // lanes8 with <= 8 output channels and rows of 4-multiples: conv2d_column_quads.
    {"quads_oc4_3x3_row_tail", 2, 6, 9, 16, 4, 3, 3, params(1, 1, 1, 1), true, true},
    {"quads_oc6_k7s2_partial_group", 1, 9, 13, 24, 6, 7, 7, params(2, 2, 3, 3)},
    {"quads_oc1_k5s2", 2, 3, 10, 16, 1, 5, 5, params(2, 2, 2, 2), false},
    {"quads_oc8_1x1", 1, 5, 7, 12, 8, 1, 1, params(1, 1, 0, 0)},
    {"quads_oc3_k5_pad2", 1, 4, 6, 8, 3, 5, 5, params(1, 1, 2, 2)},
    {"quads_oc8_k7_dilation2", 2, 8, 11, 20, 8, 7, 7, params(1, 1, 6, 6, 2, 2), true, true},  // DepthNet's dilated 7x7
    {"quads_oc5_k3_dilation3x1", 1, 4, 9, 16, 5, 3, 3, params(1, 1, 3, 1, 3, 1)},
    {"quads_oc27_wide_rows", 1, 10, 5, 32, 27, 3, 3, params(1, 1, 1, 1), true, true},  // 8 quads a row
    {"quads_oc32_k3s2_wide_rows", 1, 6, 7, 64, 32, 3, 3, params(2, 2, 1, 1)},
    // Rows narrower than 8 pixels (DepthNet's bottleneck): the direct kernels' narrow tiles.
    {"narrow_2x4_20to12", 3, 20, 2, 4, 12, 3, 3, params(1, 1, 1, 1), true, true},
    {"narrow_k4s2_to_1x2", 3, 10, 2, 4, 9, 4, 4, params(2, 2, 1, 1)},
};

class Conv2dForward : public ::testing::TestWithParam<Case> {};

TEST_P(Conv2dForward, MatchesReference) {
  const Case& k = GetParam();
  const auto g = k.geometry();
  const HostTensor x = random_tensor(k.x_shape(), 11), w = random_tensor(k.w_shape(), 12);
  const HostTensor b = random_tensor(Shape{k.OC}, 13);
  const auto xd = to_double(x.data), wd = to_double(w.data), bd = to_double(b.data);
  const auto want = ref::conv2d_forward<double>(g, xd, wd, k.bias ? &bd : nullptr);
  const double atol = tol(k.C * k.KH * k.KW);
  // Accumulation: start from `base` and expect base + y.
  const HostTensor base = random_tensor(k.y_shape(), 14);
  auto want_plus = want;
  for (size_t i = 0; i < want_plus.size(); ++i) want_plus[i] += base.data[i];
  const HostTensor* bias = k.bias ? &b : nullptr;

  for (KernelVariant v : kernel_variants()) {
    ScopedKernelVariant use(v);
    const std::string tag = std::string(k.name) + variant_tag(v) + " (" + variant(Conv2dPass::Forward, k) + ")";
    OpResult r = run_op(k.bias ? std::vector<HostTensor>{x, w, b} : std::vector<HostTensor>{x, w},
                        [&](Graph& gr, const std::vector<Tensor>& in) {
                          return ops::conv2d(gr, in[0], in[1], k.bias ? in[2] : Tensor(), k.p);
                        });
    EXPECT_EQ(r.shape, k.y_shape());
    expect_close(r.output, want, atol, 1e-5, tag);
    if (test_accumulate(v, k))
      expect_close(run_pass(k, Conv2dPass::Forward, &x, &w, bias, nullptr, k.y_shape(), &base.data), want_plus, atol,
                   1e-5, tag + " accumulate");
  }
}

INSTANTIATE_TEST_SUITE_P(Shapes, Conv2dForward, ::testing::ValuesIn(kForwardCases),
                         case_name);

// The shapes above are meant to reach the lanes8 kernels and their tails; make sure they do
// (a change of the variant rules would otherwise leave paths untested).
TEST(Conv2dVariants, Lanes8PathsAreTaken) {
  if (!supports(KernelVariant::Lanes8)) GTEST_SKIP() << "device has no 8-lane subgroups: no lanes8 kernels";
  ScopedKernelVariant use(KernelVariant::Lanes8);
  const Case big{"", 4, 64, 64, 208, 64, 3, 3, params(1, 1, 1, 1)};
  // A 3x3 stride-1 layer of this size takes Winograd (conv2d_winograd.hpp) unless it is off.
  EXPECT_EQ(variant(Conv2dPass::Forward, big), "winograd F(4x4)");
  EXPECT_EQ(variant(Conv2dPass::BackwardData, big), "winograd F(4x4)");
  EXPECT_EQ(variant(Conv2dPass::BackwardWeight, big), "winograd F(4x4)");
  setenv("EPC_CONV_WINOGRAD", "0", 1);
  EXPECT_EQ(variant(Conv2dPass::Forward, big), "direct q2 r4 p16 sg4");
  EXPECT_EQ(variant(Conv2dPass::BackwardData, big), "direct-t q2 r4 p16 sg4");
  EXPECT_EQ(variant(Conv2dPass::BackwardWeight, big).rfind("direct ocb32 p8 splits", 0), 0u)
      << variant(Conv2dPass::BackwardWeight, big);
  unsetenv("EPC_CONV_WINOGRAD");
  for (const Case& k : kForwardCases) {
    if (std::strncmp(k.name, "pixel_", 6) == 0) {
      EXPECT_EQ(variant(Conv2dPass::Forward, k).rfind("pixel-lanes", 0), 0u) << k.name;
    }
    if (std::strncmp(k.name, "quads_", 6) == 0) {
      EXPECT_EQ(variant(Conv2dPass::Forward, k).rfind("column-quads", 0), 0u) << k.name;
    }
    if (std::strncmp(k.name, "fast_", 5) != 0) continue;
    EXPECT_EQ(variant(Conv2dPass::Forward, k).rfind("direct", 0), 0u) << k.name;
    // Few input channels and rows of 8-multiples: the input gradient takes column quads.
    const std::string bwd_data = variant(Conv2dPass::BackwardData, k);
    const bool quads = k.C <= 16 && k.W % (4 * k.p.stride_w) == 0 && k.p.dilation_w == 1 && k.p.dilation_h == 1;
    EXPECT_EQ(bwd_data.rfind(quads ? "column-quads-t" : "direct-t", 0), 0u)
        << k.name << ": " << bwd_data;
    EXPECT_EQ(variant(Conv2dPass::BackwardWeight, k).rfind("direct", 0), 0u) << k.name;
  }
  EXPECT_EQ(variant(Conv2dPass::Forward, kForwardCases[0]), "direct q1 r4 p8 sg1");
  EXPECT_EQ(variant(Conv2dPass::Forward, kForwardCases[9]), "direct q2 r4 p16 sg2");  // 19 channels: 2 groups of 16
  EXPECT_NE(variant(Conv2dPass::BackwardWeight, kForwardCases[11]).find("ky-lanes"), std::string::npos);
  // One split: the direct weight gradient writes dw itself (accumulating in the tests' case 0).
  EXPECT_NE(variant(Conv2dPass::BackwardWeight, kForwardCases[0]).find("splits1"), std::string::npos)
      << variant(Conv2dPass::BackwardWeight, kForwardCases[0]);
  const Case nine{"", 1, 9, 14, 20, 4, 7, 7, params(2, 2, 3, 3)};  // 9 channels, 7 rows: ky-lanes too
  EXPECT_NE(variant(Conv2dPass::BackwardWeight, nine).find("ky-lanes"), std::string::npos);
}

// The tiled kernels take every shape, with the tile of conv2d.cpp's table.
TEST(Conv2dVariants, TiledPathsAreTaken) {
  if (!supports(KernelVariant::Tiled)) GTEST_SKIP() << "device cannot run the tiled kernels";
  ScopedKernelVariant use(KernelVariant::Tiled);
  const Case big{"", 4, 64, 128, 416, 64, 3, 3, params(1, 1, 1, 1)};
  EXPECT_EQ(variant(Conv2dPass::Forward, big), "tiled bm64 bn128 bk8 t8x8");
  EXPECT_EQ(variant(Conv2dPass::BackwardData, big), "tiled bm64 bn128 bk8 t8x8");
  EXPECT_EQ(variant(Conv2dPass::BackwardWeight, big).rfind("tiled bm64 bn128 bk8 t8x8 splits", 0), 0u)
      << variant(Conv2dPass::BackwardWeight, big);
  const Case wide{"", 1, 32, 8, 64, 200, 3, 3, params(1, 1, 1, 1)};
  EXPECT_EQ(variant(Conv2dPass::Forward, wide), "tiled bm128 bn128 bk8 t8x8");
  EXPECT_EQ(variant(Conv2dPass::BackwardData, wide), "tiled bm32 bn128 bk8 t4x8");
  const Case few{"", 1, 3, 64, 64, 2, 3, 3, params(1, 1, 1, 1)};
  EXPECT_EQ(variant(Conv2dPass::Forward, few), "tiled bm8 bn256 bk8 t4x4");
  EXPECT_EQ(variant(Conv2dPass::BackwardWeight, few).rfind("tiled bm8 bn256 bk8 t4x4", 0), 0u);
  const Case ch16{"", 1, 16, 64, 64, 16, 3, 3, params(1, 1, 1, 1)};
  EXPECT_EQ(variant(Conv2dPass::Forward, ch16), "tiled bm16 bn256 bk8 t4x8");
  for (const Case& k : kForwardCases)
    for (Conv2dPass pass : {Conv2dPass::Forward, Conv2dPass::BackwardData, Conv2dPass::BackwardWeight})
      EXPECT_EQ(variant(pass, k).rfind("tiled ", 0), 0u) << k.name << ": " << variant(pass, k);
}

// Under the tiled variant a convolution and its gradients record the tiled kernels, and
// nothing of the other variants.
TEST(Conv2dVariants, TiledKernelsAreRecorded) {
  if (!supports(KernelVariant::Tiled)) GTEST_SKIP() << "device cannot run the tiled kernels";
  ScopedKernelVariant use(KernelVariant::Tiled);
  const KernelCache& kc = ctx().kernels();
  const char* tiled[] = {"conv2d_tiled", "conv2d_tiled_bwd_data", "conv2d_tiled_bwd_weight"};
  const char* others[] = {"conv2d", "conv2d_bwd_data", "conv2d_bwd_weight", "conv2d_direct", "conv2d_bwd_weight_direct"};
  std::vector<size_t> tiled_before, others_before;
  for (const char* s : tiled) tiled_before.push_back(kc.requests(s));
  for (const char* s : others) others_before.push_back(kc.requests(s));
  const Case k{"recorded", 1, 4, 6, 7, 5, 3, 3, params(2, 2, 1, 1)};
  Graph g(ctx());
  Tensor x = g.input(k.x_shape(), "x"), w = g.input(k.w_shape(), "w"), b = g.input(Shape{k.OC}, "b");
  for (Tensor* t : {&x, &w, &b}) t->set_requires_grad(true);
  g.backward(ops::sum(g, ops::conv2d(g, x, w, b, k.p)));
  for (size_t i = 0; i < std::size(tiled); ++i) EXPECT_GT(kc.requests(tiled[i]), tiled_before[i]) << tiled[i];
  for (size_t i = 0; i < std::size(others); ++i) EXPECT_EQ(kc.requests(others[i]), others_before[i]) << others[i];
}

// Past the device's workgroup-count limit the tiled kernels' pixel tiles wrap from x into z
// (EPC_CONV_MAX_GROUPS_X lowers the limit): the same kernel, so the same bits.
TEST(Conv2dVariants, TiledGridWrapsIntoZ) {
  if (!supports(KernelVariant::Tiled)) GTEST_SKIP() << "device cannot run the tiled kernels";
  ScopedKernelVariant use(KernelVariant::Tiled);
  const Case k{"wrap", 2, 5, 9, 30, 6, 3, 3, params(1, 1, 1, 1)};  // 540 pixels: 3 tiles of 256 (2 per phase)
  const HostTensor x = random_tensor(k.x_shape(), 61), w = random_tensor(k.w_shape(), 62);
  const HostTensor dy = random_tensor(k.y_shape(), 63);
  auto both = [&] {
    return std::pair{run_pass(k, Conv2dPass::Forward, &x, &w, nullptr, nullptr, k.y_shape()),
                     run_pass(k, Conv2dPass::BackwardData, nullptr, &w, nullptr, &dy, k.x_shape())};
  };
  const auto plain = both();
  setenv("EPC_CONV_MAX_GROUPS_X", "2", 1);
  const auto wrapped = both();
  unsetenv("EPC_CONV_MAX_GROUPS_X");
  EXPECT_EQ(plain.first, wrapped.first) << "forward";
  EXPECT_EQ(plain.second, wrapped.second) << "backward data";
  expect_close(plain.first, ref::conv2d_forward<double>(k.geometry(), to_double(x.data), to_double(w.data)),
               tol(k.C * 9), 1e-5, "forward");
}

// ---- gradients against finite differences -----------------------------------------------

const Case kGradCases[] = {
    {"k3_pad1_batch2", 2, 3, 7, 6, 4, 3, 3, params(1, 1, 1, 1)},
    {"k3_stride2", 2, 3, 9, 8, 5, 3, 3, params(2, 2, 1, 1)},
    {"k3_dilation2", 1, 4, 8, 9, 3, 3, 3, params(1, 1, 2, 2, 2, 2)},
    {"k7_stride2_pad3", 1, 2, 11, 10, 3, 7, 7, params(2, 2, 3, 3), false},
    {"k1_pad1", 1, 3, 5, 4, 2, 1, 1, params(1, 1, 1, 1)},  // padding beyond the kernel's reach
    {"k2x3_stride_2x1_dil_1x2", 2, 3, 7, 9, 4, 2, 3, params(2, 1, 1, 0, 1, 2)},
};

class Conv2dGrad : public ::testing::TestWithParam<Case> {};

TEST_P(Conv2dGrad, MatchesFiniteDifferences) {
  const Case& k = GetParam();
  const auto g = k.geometry();
  std::vector<HostTensor> in = {random_tensor(k.x_shape(), 21), random_tensor(k.w_shape(), 22)};
  if (k.bias) in.push_back(random_tensor(Shape{k.OC}, 23));
  const HostTensor dy = random_tensor(k.y_shape(), 24);
  ReferenceOp reference = [&](const std::vector<std::vector<double>>& v) {
    return ref::conv2d_forward<double>(g, v[0], v[1], k.bias ? &v[2] : nullptr);
  };
  std::vector<std::vector<double>> fd;
  for (size_t i = 0; i < in.size(); ++i) fd.push_back(finite_difference(reference, in, i, dy.data));
  const int64_t pixels = k.N * g.OH() * g.OW();
  for (KernelVariant v : kernel_variants()) {
    ScopedKernelVariant use(v);
    const std::string tag = std::string(k.name) + variant_tag(v);
    OpResult r = run_op(in, [&](Graph& gr, const std::vector<Tensor>& t) {
      return ops::conv2d(gr, t[0], t[1], k.bias ? t[2] : Tensor(), k.p);
    }, &dy.data);
    expect_close(r.grads[0], fd[0], tol(k.OC * k.KH * k.KW), 1e-5, tag + " dx");
    expect_close(r.grads[1], fd[1], tol(pixels), 1e-5, tag + " dw");
    if (k.bias) expect_close(r.grads[2], fd[2], tol(pixels), 1e-5, tag + " db");
  }
}

INSTANTIATE_TEST_SUITE_P(Shapes, Conv2dGrad, ::testing::ValuesIn(kGradCases),
                         case_name);

// ---- every backward kernel of every variant against the analytic reference ---------------

const Case kBackwardCases[] = {
    {"fast_64to64_3x3", 1, 64, 6, 40, 64, 3, 3, params(1, 1, 1, 1)},
    {"fast_channel_tails", 2, 11, 5, 21, 19, 3, 3, params(1, 1, 1, 1)},
    {"fast_k7s2_3to32", 1, 3, 16, 40, 32, 7, 7, params(2, 2, 3, 3)},
    {"stride2_20to16", 2, 20, 9, 19, 16, 3, 3, params(2, 2, 1, 1), true, true},
    {"many_out_channels_67", 1, 9, 5, 11, 67, 3, 3, params(1, 1, 1, 1)},  // two weight blocks, the second partial
    {"dilation2_wide", 1, 12, 6, 33, 10, 3, 3, params(1, 1, 2, 2, 2, 2)},
    {"k1_pad1_1x1", 2, 10, 4, 9, 12, 1, 1, params(1, 1, 1, 1), true, true},
    {"stride3_k5", 1, 5, 13, 17, 9, 5, 5, params(3, 3, 2, 2)},
    {"long_rows_split", 4, 8, 24, 16, 8, 3, 3, params(1, 1, 1, 1)},  // many splits of K
    {"ky_lanes_9to4_k7s2", 2, 9, 14, 20, 4, 7, 7, params(2, 2, 3, 3), true, true},  // weight rows over lanes
    // Rows narrower than 8 pixels: 2, 4 and 8 rows per step of the direct weight gradient,
    // partial last steps (3 and 5 rows), an idle column (3 of 4).
    {"narrow_rows2_2x4", 3, 20, 2, 4, 12, 3, 3, params(1, 1, 1, 1), true, true},
    {"narrow_rows4_k4s2_1x2", 3, 10, 2, 4, 9, 4, 4, params(2, 2, 1, 1), true, true},
    {"narrow_rows8_1x1", 5, 7, 1, 1, 6, 3, 3, params(1, 1, 1, 1)},
    {"narrow_rows2_3cols", 1, 6, 5, 3, 10, 3, 3, params(1, 1, 1, 1)},
    // Tiled: tails in M, N and K of each pass's GEMM, the phases of the input gradient.
    {"tails_81to115_k3", 1, 81, 5, 7, 115, 3, 3, params(1, 1, 1, 1)},
    {"k4s2_8to16_transposed_conv", 2, 8, 10, 14, 16, 4, 4, params(2, 2, 1, 1)},  // conv_transpose2d's k4 s2
    {"k7s2_3to8", 1, 3, 16, 20, 8, 7, 7, params(2, 2, 3, 3)},
    {"s2_d2_phase_without_taps", 1, 5, 9, 10, 6, 3, 3, params(2, 2, 2, 2, 2, 2)},  // odd rows: no tap reaches
    // lanes8 input gradients with <= 16 input channels and rows of 4-multiples: column quads ...
    {"quads_t_k4s2_4to8", 2, 4, 12, 16, 8, 4, 4, params(2, 2, 1, 1)},  // conv_transpose2d 8 -> 4
    {"quads_t_3x3_6to4_partial_group", 1, 6, 9, 12, 4, 3, 3, params(1, 1, 1, 1), true, true},
    {"quads_t_k7s2_3to8", 1, 3, 13, 24, 8, 7, 7, params(2, 2, 3, 3)},
    {"quads_t_k5_16to16", 1, 16, 6, 8, 16, 5, 5, params(1, 1, 2, 2)},
    // ... and with more input channels where dy has at most 32 and the rows 8 column blocks.
    {"quads_t_3x3_40to12_wide", 1, 40, 6, 32, 12, 3, 3, params(1, 1, 1, 1), true, true},
    {"quads_t_k4s2_21to20_wide", 1, 21, 6, 64, 20, 4, 4, params(2, 2, 1, 1)},
};

class Conv2dBackward : public ::testing::TestWithParam<Case> {};

TEST(Conv2dVariants, ColumnQuadsInputGradientIsTaken) {
  if (!supports(KernelVariant::Lanes8)) GTEST_SKIP() << "device has no 8-lane subgroups: no lanes8 kernels";
  ScopedKernelVariant use(KernelVariant::Lanes8);
  for (const Case& k : kBackwardCases)
    if (std::strncmp(k.name, "quads_t_", 8) == 0) {
      EXPECT_EQ(variant(Conv2dPass::BackwardData, k).rfind("column-quads-t", 0), 0u) << k.name;
    }
}

TEST_P(Conv2dBackward, EveryKernelMatchesReference) {
  const Case& k = GetParam();
  const auto g = k.geometry();
  const HostTensor x = random_tensor(k.x_shape(), 31), w = random_tensor(k.w_shape(), 32);
  const HostTensor dy = random_tensor(k.y_shape(), 33);
  const auto xd = to_double(x.data), wd = to_double(w.data), dyd = to_double(dy.data);
  const auto dx = ref::conv2d_backward_data<double>(g, dyd, wd);
  const auto dw = ref::conv2d_backward_weight<double>(g, dyd, xd);
  const auto db = ref::conv2d_backward_bias<double>(g, dyd);
  const int64_t pixels = k.N * g.OH() * g.OW();
  // Accumulation: start from `base` and expect base + gradient.
  const HostTensor base_x = random_tensor(k.x_shape(), 34), base_w = random_tensor(k.w_shape(), 35);
  auto plus = [](std::vector<double> a, const std::vector<float>& b) {
    for (size_t i = 0; i < a.size(); ++i) a[i] += b[i];
    return a;
  };
  for (KernelVariant v : kernel_variants()) {
    ScopedKernelVariant use(v);
    const std::string tag = std::string(k.name) + variant_tag(v) + " ";
    expect_close(run_pass(k, Conv2dPass::BackwardData, nullptr, &w, nullptr, &dy, k.x_shape()), dx,
                 tol(k.OC * k.KH * k.KW), 1e-5, tag + variant(Conv2dPass::BackwardData, k) + " dx");
    if (test_accumulate(v, k))
      expect_close(run_pass(k, Conv2dPass::BackwardData, nullptr, &w, nullptr, &dy, k.x_shape(), &base_x.data),
                   plus(dx, base_x.data), tol(k.OC * k.KH * k.KW), 1e-5, tag + " dx accumulate");
    const std::string wtag = tag + variant(Conv2dPass::BackwardWeight, k);
    expect_close(run_pass(k, Conv2dPass::BackwardWeight, &x, nullptr, nullptr, &dy, k.w_shape()), dw, tol(pixels),
                 1e-5, wtag + " dw");
    expect_close(run_pass(k, Conv2dPass::BackwardWeight, &x, nullptr, nullptr, &dy, k.w_shape(), &base_w.data),
                 plus(dw, base_w.data), tol(pixels), 1e-5, wtag + " dw accumulate");
    expect_close(run_pass(k, Conv2dPass::BackwardBias, nullptr, nullptr, nullptr, &dy, Shape{k.OC}), db, tol(pixels),
                 1e-5, tag + " db");
  }
}

INSTANTIATE_TEST_SUITE_P(Shapes, Conv2dBackward, ::testing::ValuesIn(kBackwardCases),
                         case_name);

// The narrow cases above reach the direct kernels' narrow tiles: several rows per step in the
// weight gradient, fewer columns per row in the forward and input gradient.
TEST(Conv2dVariants, NarrowRowsTakeTheNarrowTiles) {
  if (!supports(KernelVariant::Lanes8)) GTEST_SKIP() << "device has no 8-lane subgroups: no lanes8 kernels";
  ScopedKernelVariant use(KernelVariant::Lanes8);
  auto find = [](const char* name) -> const Case& {
    return *std::find_if(std::begin(kBackwardCases), std::end(kBackwardCases),
                         [&](const Case& b) { return std::strcmp(b.name, name) == 0; });
  };
  const std::pair<const char*, const char*> rows[] = {{"narrow_rows2_2x4", " rows2 "},
                                                      {"narrow_rows4_k4s2_1x2", " rows4 "},
                                                      {"narrow_rows8_1x1", " rows8 "},
                                                      {"narrow_rows2_3cols", " rows2 "}};
  for (const auto& [name, want] : rows)
    EXPECT_NE(variant(Conv2dPass::BackwardWeight, find(name)).find(want), std::string::npos)
        << name << ": " << variant(Conv2dPass::BackwardWeight, find(name));
  EXPECT_EQ(variant(Conv2dPass::BackwardData, find("narrow_rows2_2x4")), "direct-t q2 r2 p4 sg2");
  EXPECT_EQ(variant(Conv2dPass::Forward, find("narrow_rows4_k4s2_1x2")), "direct q2 r1 p2 sg1");
  EXPECT_EQ(variant(Conv2dPass::Forward, find("narrow_rows8_1x1")), "direct q1 r1 p1 sg1");
}

// The lanes8 kernels' texel-buffer loads (their default where the tensors fit the texel
// limits) and their storage-buffer loads (forced with EPC_CONV_SSBO=1, and taken by
// themselves past maxTexelBufferElements, lowered here with EPC_MAX_TEXEL_ELEMENTS) run the
// same arithmetic in the same order: the same bits in every pass. So does the forward of
// conv2d_pixel_lanes (few output channels; texel loads only), whose fallback is conv2d_direct.
TEST(Conv2dVariants, TexelAndStorageBufferPathsAgreeBitwise) {
  if (!supports(KernelVariant::Lanes8)) GTEST_SKIP() << "device has no 8-lane subgroups: no lanes8 kernels";
  ScopedKernelVariant use(KernelVariant::Lanes8);
  auto texel_requests = [] {
    auto& kc = test::ctx().kernels();
    return kc.requests("conv2d_direct_texel") + kc.requests("conv2d_bwd_weight_direct_texel") +
           kc.requests("conv2d_pixel_lanes") + kc.requests("conv2d_column_quads") +
           kc.requests("conv2d_column_quads_bwd_data");
  };
  std::vector<const Case*> cases = {&kBackwardCases[0], &kForwardCases[9]};
  for (const Case& k : kForwardCases)
    if (std::strncmp(k.name, "pixel_", 6) == 0 || std::strncmp(k.name, "quads_", 6) == 0) cases.push_back(&k);
  for (const Case& k : kBackwardCases)
    if (std::strncmp(k.name, "quads_t_", 8) == 0) cases.push_back(&k);
  for (const Case* k : cases) {
    const HostTensor x = random_tensor(k->x_shape(), 41), w = random_tensor(k->w_shape(), 42);
    const HostTensor b = random_tensor(Shape{k->OC}, 43), dy = random_tensor(k->y_shape(), 44);
    auto passes = [&] {
      return std::vector<std::vector<float>>{
          run_pass(*k, Conv2dPass::Forward, &x, &w, &b, nullptr, k->y_shape()),
          run_pass(*k, Conv2dPass::BackwardData, nullptr, &w, nullptr, &dy, k->x_shape()),
          run_pass(*k, Conv2dPass::BackwardWeight, &x, nullptr, nullptr, &dy, k->w_shape())};
    };
    const size_t before = texel_requests();
    const auto ref = passes();
    ASSERT_GE(texel_requests(), before + 3) << "the default path of " << k->name << " is the texel kernels";
    for (const auto& [var, val] : {std::pair{"EPC_CONV_SSBO", "1"}, std::pair{"EPC_MAX_TEXEL_ELEMENTS", "16"}}) {
      setenv(var, val, 1);
      const size_t texel_before = texel_requests();
      const auto out = passes();
      unsetenv(var);
      EXPECT_EQ(texel_requests(), texel_before) << "with " << var << " no texel kernel is recorded";
      for (size_t i = 0; i < out.size(); ++i)
        EXPECT_EQ(out[i], ref[i]) << k->name << " pass " << i << " with " << var;
    }
    // The column-quads kernels' weight pack reads w through a storage buffer when the
    // element-wise inputs do (EPC_TENSOR_IO_SSBO): the same packed values, the same bits.
    if (std::strncmp(k->name, "quads_", 6) == 0) {
      KernelCache& kc = ctx().kernels();
      const size_t packs = kc.requests("conv2d_pack_weights");
      setenv("EPC_TENSOR_IO_SSBO", "1", 1);
      const auto out = passes();
      unsetenv("EPC_TENSOR_IO_SSBO");
      EXPECT_GT(kc.requests("conv2d_pack_weights"), packs) << k->name << ": the storage-buffer pack was not taken";
      for (size_t i = 0; i < out.size(); ++i)
        EXPECT_EQ(out[i], ref[i]) << k->name << " pass " << i << " with EPC_TENSOR_IO_SSBO";
    }
  }
}

// Tensors larger than one storage binding (EPC_MAX_STORAGE_RANGE lowers the limit) go through
// conv2d in batch slices: the output and the input gradient are the same computation per image
// (the same bits), the weight and bias gradients sum the slices in order (float rounding), under
// every kernel variant; and more dispatches are recorded than without slicing.
TEST(Conv2dSlices, TensorsOverOneBindingGoInBatchSlices) {
  const Case k{"slices", 5, 6, 9, 16, 7, 3, 3, params(1, 1, 1, 1)};  // image planes of 16-byte multiples
  const HostTensor x = random_tensor(k.x_shape(), 71), w = random_tensor(k.w_shape(), 72);
  const HostTensor b = random_tensor(Shape{k.OC}, 73), dy = random_tensor(k.y_shape(), 74);
  auto passes = [&](size_t* dispatches) {
    size_t n[4] = {};
    std::vector<std::vector<float>> out = {
        run_pass(k, Conv2dPass::Forward, &x, &w, &b, nullptr, k.y_shape(), nullptr, &n[0]),
        run_pass(k, Conv2dPass::BackwardData, nullptr, &w, nullptr, &dy, k.x_shape(), nullptr, &n[1]),
        run_pass(k, Conv2dPass::BackwardWeight, &x, nullptr, nullptr, &dy, k.w_shape(), nullptr, &n[2]),
        run_pass(k, Conv2dPass::BackwardBias, nullptr, nullptr, nullptr, &dy, Shape{k.OC}, nullptr, &n[3])};
    for (int i = 0; i < 4; ++i) dispatches[i] = n[i];
    return out;
  };
  const size_t image_bytes = size_t(k.OC * k.H * k.W) * sizeof(float);  // the largest per image: y, dy
  for (KernelVariant v : kernel_variants()) {
    ScopedKernelVariant use(v);
    size_t whole_n[4], sliced_n[4];
    const auto whole = passes(whole_n);
    setenv("EPC_MAX_STORAGE_RANGE", std::to_string(2 * image_bytes + image_bytes / 2).c_str(), 1);  // 2 images
    std::vector<std::vector<float>> sliced;
    try {
      sliced = passes(sliced_n);
    } catch (...) {
      unsetenv("EPC_MAX_STORAGE_RANGE");
      throw;
    }
    unsetenv("EPC_MAX_STORAGE_RANGE");
    for (int i = 0; i < 4; ++i) EXPECT_GT(sliced_n[i], whole_n[i]) << "pass " << i << variant_tag(v);
    EXPECT_EQ(sliced[0], whole[0]) << "output" << variant_tag(v);
    EXPECT_EQ(sliced[1], whole[1]) << "input gradient" << variant_tag(v);
    expect_close(sliced[2], to_double(whole[2]), tol(k.N * k.H * k.W), 1e-5, "weight gradient" + variant_tag(v));
    expect_close(sliced[3], to_double(whole[3]), tol(k.N * k.H * k.W), 1e-5, "bias gradient" + variant_tag(v));
  }
}

// conv2d_relu gives the bits of conv2d followed by relu, forward and every gradient, under every
// kernel variant, on a shape of conv2d_direct and one of conv2d_pixel_lanes.
TEST(Conv2dRelu, MatchesConvThenReluBitwise) {
  const Case* pixel = nullptr;
  for (const Case& k : kForwardCases)
    if (std::strcmp(k.name, "pixel_oc2_3x3_tails") == 0) pixel = &k;
  ASSERT_NE(pixel, nullptr);
  for (const Case* k : {&kBackwardCases[0], pixel}) {
    const HostTensor x = random_tensor(k->x_shape(), 61), w = random_tensor(k->w_shape(), 62);
    const HostTensor b = random_tensor(Shape{k->OC}, 63), dy = random_tensor(k->y_shape(), 64);
    auto op = [k](bool fused) -> test::DeviceOp {
      return [k, fused](Graph& g, const std::vector<Tensor>& in) {
        return fused ? ops::conv2d_relu(g, in[0], in[1], in[2], k->p)
                     : ops::relu(g, ops::conv2d(g, in[0], in[1], in[2], k->p));
      };
    };
    for (KernelVariant v : kernel_variants()) {
      ScopedKernelVariant use(v);
      const auto fused = test::run_op({x, w, b}, op(true), &dy.data);
      const auto plain = test::run_op({x, w, b}, op(false), &dy.data);
      EXPECT_EQ(fused.output, plain.output) << k->name << variant_tag(v);
      for (size_t i = 0; i < 3; ++i)
        EXPECT_EQ(fused.grads[i], plain.grads[i]) << k->name << variant_tag(v) << " gradient " << i;
      size_t zeros = 0;
      for (float y : fused.output) zeros += y == 0.0f;
      EXPECT_GT(zeros, fused.output.size() / 4) << "about half the outputs are clipped";
    }
  }
}

// conv2d_leaky_relu gives the bits of conv2d followed by leaky_relu, forward and every gradient,
// under every kernel variant; its slope is checked.
TEST(Conv2dLeakyRelu, MatchesConvThenLeakyReluBitwise) {
  const Case& k = kBackwardCases[0];
  const HostTensor x = random_tensor(k.x_shape(), 51), w = random_tensor(k.w_shape(), 52);
  const HostTensor b = random_tensor(Shape{k.OC}, 53), dy = random_tensor(k.y_shape(), 54);
  auto op = [&k](bool fused) -> test::DeviceOp {
    return [&k, fused](Graph& g, const std::vector<Tensor>& in) {
      return fused ? ops::conv2d_leaky_relu(g, in[0], in[1], in[2], k.p, 0.1f)
                   : ops::leaky_relu(g, ops::conv2d(g, in[0], in[1], in[2], k.p), 0.1f);
    };
  };
  for (KernelVariant v : kernel_variants()) {
    ScopedKernelVariant use(v);
    const auto fused = test::run_op({x, w, b}, op(true), &dy.data);
    const auto plain = test::run_op({x, w, b}, op(false), &dy.data);
    EXPECT_EQ(fused.output, plain.output) << variant_tag(v);
    for (size_t i = 0; i < 3; ++i) EXPECT_EQ(fused.grads[i], plain.grads[i]) << variant_tag(v) << " gradient " << i;
  }
  Graph g(test::ctx());
  Tensor xi = g.input(k.x_shape(), "x"), wi = g.input(k.w_shape(), "w");
  test::expect_error([&] { ops::conv2d_leaky_relu(g, xi, wi, Tensor(), k.p, 0.0f); }, {"conv2d_leaky_relu", "slope"});
}

// ---- autograd: accumulation, repeatability, profiler costs -------------------------------

struct TwoConvGraph {
  Tensor x, w, b, u1, u2, y1, y2;
};

// x, w and b each feed two convolutions (stride 1 and stride 2), so that each of their
// gradients is the sum of two contributions: the second backward closure accumulates.
TwoConvGraph build_two_convs(Graph& g, const Case& k) {
  TwoConvGraph t;
  t.x = g.input(k.x_shape(), "x");
  t.w = g.input(k.w_shape(), "w");
  t.b = g.input(Shape{k.OC}, "b");
  for (Tensor* p : {&t.x, &t.w, &t.b}) p->set_requires_grad(true);
  const Conv2dParams p2 = Conv2dParams::square(2, 1);
  t.y1 = ops::conv2d(g, t.x, t.w, t.b, k.p);
  t.y2 = ops::conv2d(g, t.x, t.w, t.b, p2);
  t.u1 = g.input(t.y1.shape(), "u1");
  t.u2 = g.input(t.y2.shape(), "u2");
  Tensor loss = ops::add(g, ops::sum(g, ops::mul(g, t.y1, t.u1)), ops::sum(g, ops::mul(g, t.y2, t.u2)));
  g.backward(loss);
  for (const Tensor& v : {t.y1, t.y2, g.grad(t.x), g.grad(t.w), g.grad(t.b)}) g.fetch(v);
  return t;
}

const Case kAutogradCase{"autograd", 2, 12, 10, 23, 16, 3, 3, params(1, 1, 1, 1)};

TEST(Conv2dAutograd, GradientsOfSharedInputsAccumulate) {
  const Case& k = kAutogradCase;
  const HostTensor x = random_tensor(k.x_shape(), 41), w = random_tensor(k.w_shape(), 42), b = random_tensor(Shape{k.OC}, 43);
  ref::ConvGeometry g1 = k.geometry(), g2 = g1;
  g2.SH = g2.SW = 2;
  const HostTensor u1 = random_tensor(Shape{k.N, k.OC, g1.OH(), g1.OW()}, 44);
  const HostTensor u2 = random_tensor(Shape{k.N, k.OC, g2.OH(), g2.OW()}, 45);
  const auto xd = to_double(x.data), wd = to_double(w.data), u1d = to_double(u1.data), u2d = to_double(u2.data);
  auto sum = [](std::vector<double> a, const std::vector<double>& b2) {
    for (size_t i = 0; i < a.size(); ++i) a[i] += b2[i];
    return a;
  };
  const auto dx = sum(ref::conv2d_backward_data<double>(g1, u1d, wd), ref::conv2d_backward_data<double>(g2, u2d, wd));
  const auto dw = sum(ref::conv2d_backward_weight<double>(g1, u1d, xd), ref::conv2d_backward_weight<double>(g2, u2d, xd));
  const auto db = sum(ref::conv2d_backward_bias<double>(g1, u1d), ref::conv2d_backward_bias<double>(g2, u2d));
  const int64_t pixels = k.N * g1.OH() * g1.OW();
  for (KernelVariant v : kernel_variants()) {
    ScopedKernelVariant use(v);
    Graph g(ctx());
    TwoConvGraph t = build_two_convs(g, k);
    g.set_input(t.x, x.data);
    g.set_input(t.w, w.data);
    g.set_input(t.b, b.data);
    g.set_input(t.u1, u1.data);
    g.set_input(t.u2, u2.data);
    g.run();
    const std::string tag = variant_tag(v);
    expect_close(g.read(g.grad(t.x)), dx, 2 * tol(k.OC * 9), 1e-5, "dx = dx1 + dx2" + tag);
    expect_close(g.read(g.grad(t.w)), dw, 2 * tol(pixels), 1e-5, "dw = dw1 + dw2" + tag);
    expect_close(g.read(g.grad(t.b)), db, 2 * tol(pixels), 1e-5, "db = db1 + db2" + tag);
  }
}

TEST(Conv2dAutograd, ReplaysAreBitwiseIdentical) {
  const Case& k = kAutogradCase;
  for (KernelVariant v : kernel_variants()) {
    ScopedKernelVariant use(v);
    Graph g(ctx());
    TwoConvGraph t = build_two_convs(g, k);
    g.set_input(t.x, random_tensor(k.x_shape(), 51).data);
    g.set_input(t.w, random_tensor(k.w_shape(), 52).data);
    g.set_input(t.b, random_tensor(Shape{k.OC}, 53).data);
    g.set_input(t.u1, random_tensor(t.y1.shape(), 54).data);
    g.set_input(t.u2, random_tensor(t.y2.shape(), 55).data);
    const Tensor outs[] = {t.y1, t.y2, g.grad(t.x), g.grad(t.w), g.grad(t.b)};
    g.run();
    std::vector<std::vector<float>> first;
    for (const Tensor& o : outs) first.push_back(g.read(o));
    g.run();
    for (size_t i = 0; i < first.size(); ++i) {
      const auto again = g.read(outs[i]);
      ASSERT_EQ(again.size(), first[i].size());
      EXPECT_EQ(std::memcmp(again.data(), first[i].data(), again.size() * sizeof(float)), 0)
          << "output " << i << " (" << outs[i].name() << ") differs between replays" << variant_tag(v);
    }
  }
}

TEST(Conv2dAutograd, ProfilerCostsAreTwiceTheMacs) {
  if (!ctx().timestamps_supported()) GTEST_SKIP() << "no timestamp queries";
  const Case k{"cost", 2, 12, 10, 23, 16, 3, 3, params(1, 1, 1, 1)};
  for (KernelVariant v : kernel_variants()) {
    ScopedKernelVariant use(v);
    Graph g(ctx(), GraphOptions{true});
    Tensor x = g.input(k.x_shape(), "x"), w = g.input(k.w_shape(), "w"), b = g.input(Shape{k.OC}, "b");
    for (Tensor* p : {&x, &w, &b}) p->set_requires_grad(true);
    Tensor y = ops::conv2d(g, x, w, b, k.p);
    g.backward(ops::sum(g, y));
    g.set_input(x, random_tensor(k.x_shape(), 1).data);
    g.set_input(w, random_tensor(k.w_shape(), 2).data);
    g.set_input(b, random_tensor(Shape{k.OC}, 3).data);
    g.run();
    const double macs = double(y.numel()) * double(k.C * k.KH * k.KW);
    int seen = 0;
    for (const OpProfile& row : g.profile()) {
      if (row.op == "conv2d" || row.op == "conv2d_bwd_data" || row.op == "conv2d_bwd_weight") {
        EXPECT_DOUBLE_EQ(row.flops, 2 * macs) << row.op << variant_tag(v);
        EXPECT_GT(row.bytes, 0) << row.op << variant_tag(v);
        ++seen;
      }
      if (row.op == "conv2d_bwd_bias") {
        EXPECT_DOUBLE_EQ(row.flops, double(y.numel())) << variant_tag(v);
      }
    }
    EXPECT_EQ(seen, 3) << variant_tag(v);
  }
}

// Rows (n, oy) long enough that one split of the weight gradient would loop more than lavapipe
// allows an invocation (65,535 iterations: the generic kernel once summed a third of this
// layer's terms): the splits bound the loop, every variant matches the reference.
TEST(Conv2dAutograd, WeightGradientPastTheLoopLimitSumsEveryTerm) {
  ref::ConvGeometry geo;
  geo.N = 1, geo.C = 16, geo.H = 96, geo.W = 832, geo.OC = 32, geo.KH = geo.KW = 3, geo.PH = geo.PW = 1;
  const Shape xs{geo.N, geo.C, geo.H, geo.W}, ws{geo.OC, geo.C, 3, 3}, ys{geo.N, geo.OC, geo.H, geo.W};
  HostTensor x = random_tensor(xs, 61), w = random_tensor(ws, 62), dy = random_tensor(ys, 63);
  const auto expect = ref::conv2d_backward_weight<double>(geo, test::to_double(dy.data), test::to_double(x.data));
  for (KernelVariant v : kernel_variants()) {
    ScopedKernelVariant use(v);
    auto r = test::run_op({x, w},
                          [](Graph& g, const std::vector<Tensor>& in) {
                            return ops::conv2d(g, in[0], in[1], Tensor(), ops::Conv2dParams::square(1, 1));
                          },
                          &dy.data, {false, true});
    test::expect_close(r.grads[1], expect, 1e-3, 1e-4, "dw" + variant_tag(v));
  }
}

// ---- bad input ---------------------------------------------------------------------------

void expect_conv_error(const Shape& xs, const Shape& ws, const Shape* bs, const Conv2dParams& p,
                       const std::vector<std::string>& mentions) {
  Graph g(ctx());
  Tensor x = g.input(xs, "x"), w = g.input(ws, "w");
  Tensor b = bs ? g.input(*bs, "b") : Tensor();
  x.set_requires_grad(true);
  const size_t before = g.rec().command_count();
  try {
    ops::conv2d(g, x, w, b, p);
    ADD_FAILURE() << "no error for input " << xs.str() << " weight " << ws.str();
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("conv2d"), std::string::npos) << msg;
    for (const auto& m : mentions) EXPECT_NE(msg.find(m), std::string::npos) << "'" << m << "' not in: " << msg;
  }
  EXPECT_EQ(g.rec().command_count(), before) << "a failed conv2d recorded commands";
  EXPECT_FALSE(g.rec().poisoned());
  // The graph is still usable: a valid op records and runs.
  Tensor x2 = g.input(Shape{1, 2, 4, 4}, "x2"), w2 = g.input(Shape{3, 2, 3, 3}, "w2");
  Tensor y2 = ops::conv2d(g, x2, w2, Tensor(), Conv2dParams::square(1, 1));
  g.set_input(x2, std::vector<float>(32, 1.f));
  g.set_input(w2, std::vector<float>(54, 1.f));
  g.fetch(y2);
  g.run();
  EXPECT_FLOAT_EQ(g.read(y2)[5], 18.f);  // interior pixel: 2 channels x 9 taps of 1 * 1
}

TEST(Conv2dErrors, MismatchedChannels) {
  expect_conv_error(Shape{1, 3, 8, 8}, Shape{4, 5, 3, 3}, nullptr, Conv2dParams::square(1, 1),
                    {"[1, 3, 8, 8]", "[4, 5, 3, 3]", "channels"});
}

TEST(Conv2dErrors, RankNotFour) {
  expect_conv_error(Shape{3, 8, 8}, Shape{4, 3, 3, 3}, nullptr, Conv2dParams::square(1, 1), {"[3, 8, 8]", "[4, 3, 3, 3]"});
  expect_conv_error(Shape{1, 3, 8, 8}, Shape{4, 3, 9}, nullptr, Conv2dParams::square(1, 1), {"[1, 3, 8, 8]", "[4, 3, 9]"});
}

TEST(Conv2dErrors, BiasOfWrongLength) {
  const Shape b{5};
  expect_conv_error(Shape{1, 3, 8, 8}, Shape{4, 3, 3, 3}, &b, Conv2dParams::square(1, 1), {"bias", "[5]", "[4, 3, 3, 3]"});
  const Shape b2{1, 4};
  expect_conv_error(Shape{1, 3, 8, 8}, Shape{4, 3, 3, 3}, &b2, Conv2dParams::square(1, 1), {"bias", "[1, 4]"});
}

TEST(Conv2dErrors, KernelLargerThanPaddedInput) {
  expect_conv_error(Shape{1, 3, 4, 4}, Shape{4, 3, 7, 7}, nullptr, Conv2dParams::square(1, 1),
                    {"[1, 3, 4, 4]", "[4, 3, 7, 7]", "6x6"});
  expect_conv_error(Shape{1, 3, 9, 9}, Shape{4, 3, 3, 3}, nullptr, Conv2dParams::square(1, 0, 5),
                    {"[1, 3, 9, 9]", "dilation 5x5"});
}

TEST(Conv2dErrors, StrideZeroAndOtherBadParams) {
  expect_conv_error(Shape{1, 3, 8, 8}, Shape{4, 3, 3, 3}, nullptr, Conv2dParams::square(0, 1),
                    {"[1, 3, 8, 8]", "[4, 3, 3, 3]", "stride 0x0"});
  expect_conv_error(Shape{1, 3, 8, 8}, Shape{4, 3, 3, 3}, nullptr, params(1, 1, -1, 0), {"padding -1x0"});
  expect_conv_error(Shape{1, 3, 8, 8}, Shape{4, 3, 3, 3}, nullptr, params(1, 1, 1, 1, 0, 1), {"dilation 0x1"});
}

TEST(Conv2dErrors, PassWithWrongOutputShape) {
  Graph g(ctx());
  Conv2dPassArgs a;
  a.x = g.input(Shape{1, 3, 8, 8}, "x");
  a.w = g.input(Shape{4, 3, 3, 3}, "w");
  a.out = g.input(Shape{1, 4, 8, 7}, "y");
  EXPECT_THROW(ops::detail::conv2d_pass(g, Conv2dPass::Forward, a.x.shape(), a.w.shape(), Conv2dParams::square(1, 1), a),
               Error);
  EXPECT_EQ(g.rec().dispatch_count(), 0u);
}

// The weight gradient's split-K reduction reads its partial buffer through a texel buffer
// (lavapipe's default) or a storage buffer: the same bits for dx, dw and db.
TEST(Conv2d, WeightReductionTexelAndStorageBufferPathsAgreeBitwise) {
  if (!test::supports_variant(KernelVariant::Lanes8)) GTEST_SKIP() << "no lanes8 on this device";
  test::HostTensor x = test::random_tensor(Shape{2, 8, 12, 16}, 21), w = test::random_tensor(Shape{8, 8, 3, 3}, 22);
  test::HostTensor b = test::random_tensor(Shape{8}, 23), dy = test::random_tensor(Shape{2, 8, 12, 16}, 24);
  test::expect_texel_inputs_agree(
      {x, w, b},
      [](Graph& g, const std::vector<Tensor>& in) { return ops::conv2d(g, in[0], in[1], in[2], ops::Conv2dParams::square(1, 1)); },
      &dy.data, "sum_splits_texel", true, "conv2d 3x3 8->8");
}

}  // namespace
}  // namespace epc::test
