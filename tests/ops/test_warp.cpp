// grid_sample / flow_warp: forward vs the CPU reference (sample values and validity mask),
// backward vs central finite differences of the double-precision reference (image and
// coordinates / flow), exact integer shifts, non-finite coordinates, bitwise replay of the
// fixed-point atomic image gradient, accumulation, bitwise agreement of the kernel variants
// and of their load paths, and bad inputs. Every test runs under each kernel variant the
// device supports (lanes8, tiled, generic on lavapipe).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <map>
#include <random>

#include "engine/error.hpp"
#include "engine/kernel.hpp"
#include "engine/ops/elementwise.hpp"
#include "engine/ops/warp.hpp"
#include "tests/reference/warp_ref.hpp"
#include "tests/support/kernel_variants.hpp"
#include "tests/support/op_harness.hpp"
#include "tests/support/test_env.hpp"

namespace epc {
namespace {

using test::HostTensor;
using test::expect_error;
using test::kernel_variants;
using test::random_tensor;
using test::ScopedKernelVariant;
using test::variant_tag;

// Coordinates over [-1.5, W + 0.5] x [-1.5, H + 0.5] (some samples partly or wholly outside),
// with fractional parts kept in [0.1, 0.9] so that a finite-difference step never crosses an
// integer, where the bilinear interpolant has a kink.
HostTensor random_coords(int64_t N, int64_t Ho, int64_t Wo, int64_t H, int64_t W, uint32_t seed) {
  HostTensor t{Shape{N, 2, Ho, Wo}, std::vector<float>(size_t(N * 2 * Ho * Wo))};
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> fx(-1.5f, float(W) + 0.5f), fy(-1.5f, float(H) + 0.5f);
  for (int64_t n = 0; n < N; ++n)
    for (int64_t ch = 0; ch < 2; ++ch)
      for (int64_t p = 0; p < Ho * Wo; ++p) {
        float v = ch == 0 ? fx(rng) : fy(rng);
        const float f = v - std::floor(v);
        if (f < 0.1f || f > 0.9f) v = std::floor(v) + 0.1f + 0.8f * f;
        t.data[size_t((n * 2 + ch) * Ho * Wo + p)] = v;
      }
  return t;
}

// A flow whose sample points p + flow have the same fractional-part guarantee.
HostTensor random_flow(int64_t N, int64_t H, int64_t W, float range, uint32_t seed) {
  HostTensor f = random_coords(N, H, W, H, W, seed);
  std::mt19937 rng(seed + 1);
  std::uniform_real_distribution<float> d(-range, range);
  for (int64_t n = 0; n < N; ++n)
    for (int64_t ch = 0; ch < 2; ++ch)
      for (int64_t p = 0; p < H * W; ++p) {
        float& v = f.data[size_t((n * 2 + ch) * H * W + p)];
        const float frac = v - std::floor(v);
        v = std::round(d(rng)) + frac;  // integer part random, fractional part kept
      }
  return f;
}

struct SampleCase {
  int64_t N, C, H, W, Ho, Wo;
};
// Odd sizes, batch > 1, channel counts not multiples of 4, output planes whose size is and
// is not a multiple of 4 (vec4 and scalar paths), outputs larger and smaller than the image.
const SampleCase kGrid[] = {{2, 3, 7, 9, 5, 11}, {1, 5, 6, 8, 4, 4}, {3, 2, 4, 5, 9, 7}, {1, 1, 1, 1, 3, 3}};

test::DeviceOp grid_op() {
  return [](Graph& g, const std::vector<Tensor>& in) { return ops::grid_sample(g, in[0], in[1]); };
}
test::DeviceOp warp_op() {
  return [](Graph& g, const std::vector<Tensor>& in) { return ops::flow_warp(g, in[0], in[1]); };
}

// Runs op (grid_sample or flow_warp, with a validity mask) and returns output and mask, the
// mask as a kernel reads it (1 x mask): a reader after the op's last dispatch is where sync
// validation sees a barrier the op's declared accesses left out.
std::pair<std::vector<float>, std::vector<float>> run_with_valid(const HostTensor& image, const HostTensor& coords,
                                                                 bool flow) {
  Graph g(test::ctx());
  Tensor im = g.input(image.shape, "image"), cd = g.input(coords.shape, flow ? "flow" : "coords");
  Tensor valid;
  Tensor y = flow ? ops::flow_warp(g, im, cd, &valid) : ops::grid_sample(g, im, cd, &valid);
  EXPECT_TRUE(valid.defined());
  const Tensor read_back = ops::scale(g, valid, 1.0f);
  g.fetch(y);
  g.fetch(read_back);
  g.set_input(im, image.data);
  g.set_input(cd, coords.data);
  g.run();
  return {g.read(y), g.read(read_back)};
}

TEST(GridSample, ForwardMatchesReference) {
  for (const auto& c : kGrid) {
    HostTensor image = random_tensor(Shape{c.N, c.C, c.H, c.W}, 1);
    HostTensor coords = random_coords(c.N, c.Ho, c.Wo, c.H, c.W, 2);
    std::vector<double> vref;
    auto yref = ref::grid_sample<double>(test::to_double(image.data), test::to_double(coords.data), c.N, c.C, c.H, c.W,
                                         c.Ho, c.Wo, false, &vref);
    for (KernelVariant v : kernel_variants()) {
      ScopedKernelVariant use(v);
      auto [y, valid] = run_with_valid(image, coords, false);
      const std::string what = "grid_sample " + image.shape.str() + " at " + coords.shape.str() + variant_tag(v);
      // Four float products and sums of values in [-1, 1] with weights in [0, 1]: a few ulp.
      test::expect_close(y, yref, 1e-6, 1e-6, what);
      test::expect_close(valid, vref, 0, 0, what + " valid");
    }
  }
}

TEST(FlowWarp, ForwardMatchesReference) {
  for (const auto& c : {SampleCase{2, 3, 7, 9, 7, 9}, SampleCase{1, 4, 6, 8, 6, 8}, SampleCase{3, 5, 5, 3, 5, 3}}) {
    HostTensor image = random_tensor(Shape{c.N, c.C, c.H, c.W}, 3);
    HostTensor flow = random_flow(c.N, c.H, c.W, 2.0f, 4);
    std::vector<double> vref;
    auto yref = ref::grid_sample<double>(test::to_double(image.data), test::to_double(flow.data), c.N, c.C, c.H, c.W,
                                         c.H, c.W, true, &vref, true);
    for (KernelVariant v : kernel_variants()) {
      ScopedKernelVariant use(v);
      auto [y, valid] = run_with_valid(image, flow, true);
      const std::string what = "flow_warp " + image.shape.str() + variant_tag(v);
      test::expect_close(y, yref, 1e-6, 1e-6, what);
      test::expect_close(valid, vref, 0, 0, what + " valid");
    }
  }
}

// d/d(image) and d/d(coords) of sum(dy * sample). The op is linear in the image, so the
// central difference is exact up to rounding there; in the coordinates it is bilinear
// within a cell and the sample points keep 0.1 px from cell borders (h = 1e-5), so the
// difference is exact up to O(h^2) = 0 (the interpolant is linear in x for fixed y) plus
// rounding. Device tolerances: the coordinate gradient sums C products of tap differences
// (1e-5); the image gradient goes through 64-bit fixed point with a per-contribution error
// <= max|dy| * 2^-30 and one float rounding (1e-5 covers it with a wide margin).
void check_backward(const SampleCase& c, bool flow, uint32_t seed) {
  HostTensor image = random_tensor(Shape{c.N, c.C, c.H, c.W}, seed);
  HostTensor coords = flow ? random_flow(c.N, c.H, c.W, 2.0f, seed + 1) : random_coords(c.N, c.Ho, c.Wo, c.H, c.W, seed + 1);
  HostTensor dy = random_tensor(Shape{c.N, c.C, c.Ho, c.Wo}, seed + 2);
  auto ref = [&](const std::vector<std::vector<double>>& in) {
    return ref::grid_sample<double>(in[0], in[1], c.N, c.C, c.H, c.W, c.Ho, c.Wo, flow);
  };
  const auto fi = test::finite_difference(ref, {image, coords}, 0, dy.data);
  const auto fc = test::finite_difference(ref, {image, coords}, 1, dy.data);
  for (KernelVariant v : kernel_variants()) {
    ScopedKernelVariant use(v);
    auto r = test::run_op({image, coords}, flow ? warp_op() : grid_op(), &dy.data);
    const std::string what = std::string(flow ? "flow_warp " : "grid_sample ") + image.shape.str() + " " +
                             coords.shape.str() + variant_tag(v);
    test::expect_close(r.grads[0], fi, 1e-5, 1e-5, what + " dimage");
    test::expect_close(r.grads[1], fc, 1e-5, 1e-5, what + (flow ? " dflow" : " dcoords"));
  }
}

TEST(GridSample, BackwardMatchesFiniteDifferences) {
  check_backward({2, 3, 6, 7, 5, 9}, false, 10);
  check_backward({1, 5, 5, 8, 4, 4}, false, 20);
}

TEST(FlowWarp, BackwardMatchesFiniteDifferences) {
  check_backward({2, 3, 6, 7, 6, 7}, true, 30);
  check_backward({1, 2, 4, 8, 4, 8}, true, 40);
}

TEST(GridSample, ManyToOneImageGradientIsExact) {
  // Every output samples inside one 2x2 cell (heavy contention on four accumulators): the
  // image gradient is the sum of all dy * w, within the fixed-point bound.
  const SampleCase c{1, 2, 4, 4, 16, 16};
  HostTensor image = random_tensor(Shape{1, 2, 4, 4}, 50);
  HostTensor coords = random_tensor(Shape{1, 2, 16, 16}, 51, 1.1f, 1.9f);
  HostTensor dy = random_tensor(Shape{1, 2, 16, 16}, 52);
  auto ref = [&](const std::vector<std::vector<double>>& in) {
    return ref::grid_sample<double>(in[0], in[1], c.N, c.C, c.H, c.W, c.Ho, c.Wo, false);
  };
  const auto fd = test::finite_difference(ref, {image, coords}, 0, dy.data);
  for (KernelVariant v : kernel_variants()) {
    ScopedKernelVariant use(v);
    auto r = test::run_op({image, coords}, grid_op(), &dy.data, {true, false});
    // 256 contributions per tap: fixed-point error <= 256 * 2^-30, float rounding of sums ~100.
    test::expect_close(r.grads[0], fd, 1e-5, 1e-6, "contended image gradient" + variant_tag(v));
  }
}

// A smooth sub-pixel flow (zoom + swirl + a shift) over widths that are multiples of 4: the
// tiled forward takes most blocks, including blocks that stick out of the output (partial
// last block column / row) and windows that leave the image (the shift pushes samples out);
// a sharp step in the flow sends some blocks to the general fallback kernel.
HostTensor smooth_flow(int64_t N, int64_t H, int64_t W, float shift, bool step) {
  HostTensor f{Shape{N, 2, H, W}, std::vector<float>(size_t(N * 2 * H * W))};
  for (int64_t n = 0; n < N; ++n)
    for (int64_t y = 0; y < H; ++y)
      for (int64_t x = 0; x < W; ++x) {
        const double u = double(x) / double(W) - 0.5, v = double(y) / double(H) - 0.5;
        float fu = float(2.0 * u + 0.7 * std::sin(3.0 * v) + shift + 0.37 * double(n) + 0.13);
        float fv = float(1.5 * v + 0.5 * std::cos(4.0 * u) - 0.5 * shift + 0.29);
        if (step && x > W / 2 && y > H / 3) fu += 3.6f, fv -= 2.2f;
        f.data[size_t(((n * 2) * H + y) * W + x)] = fu;
        f.data[size_t(((n * 2 + 1) * H + y) * W + x)] = fv;
      }
  return f;
}

TEST(FlowWarp, TiledPathMatchesReference) {
  struct Case { SampleCase c; float shift; bool step; };
  const Case cases[] = {{{2, 3, 9, 20, 9, 20}, 0.4f, false}, {{1, 5, 7, 36, 7, 36}, -5.3f, false},
                        {{2, 2, 8, 16, 8, 16}, 2.2f, true}, {{1, 3, 5, 4, 5, 4}, 0.0f, false}};
  for (const auto& k : cases) {
    const auto& c = k.c;
    HostTensor image = random_tensor(Shape{c.N, c.C, c.H, c.W}, 100);
    HostTensor flow = smooth_flow(c.N, c.H, c.W, k.shift, k.step);
    std::vector<double> vref;
    auto yref = ref::grid_sample<double>(test::to_double(image.data), test::to_double(flow.data), c.N, c.C, c.H, c.W,
                                         c.H, c.W, true, &vref, true);
    for (KernelVariant v : kernel_variants()) {
      ScopedKernelVariant use(v);
      auto [y, valid] = run_with_valid(image, flow, true);
      const std::string what = "tiled flow_warp " + image.shape.str() + " shift " + std::to_string(k.shift) + variant_tag(v);
      test::expect_close(y, yref, 1e-6, 1e-6, what);
      test::expect_close(valid, vref, 0, 0, what + " valid");
    }
  }
}

// The backward on the same smooth flows: under lanes8 the flow gradient takes the tiled kernel
// (grid_sample_tile.comp, BWD) for blocks that fit and the general kernel's LIST mode for the
// rest (the step); the image gradient goes through the gather over inverse tap lists, and,
// with EPC_WARP_SCATTER set, through the fixed-point atomic scatter, which must give the same
// bits (under tiled and generic both runs scatter). (A smooth flow puts a sample within
// h = 1e-5 of a cell border with probability ~1e-4 per pixel; none of these do.)
TEST(FlowWarp, TiledBackwardMatchesFiniteDifferences) {
  struct Case { SampleCase c; float shift; bool step; };
  const Case cases[] = {{{2, 3, 9, 20, 9, 20}, 0.4f, false}, {{1, 4, 7, 36, 7, 36}, -5.3f, false},
                        {{2, 2, 8, 16, 8, 16}, 2.2f, true}};
  for (const auto& k : cases) {
    const auto& c = k.c;
    HostTensor image = random_tensor(Shape{c.N, c.C, c.H, c.W}, 120);
    HostTensor flow = smooth_flow(c.N, c.H, c.W, k.shift, k.step);
    HostTensor dy = random_tensor(Shape{c.N, c.C, c.H, c.W}, 121);
    auto ref = [&](const std::vector<std::vector<double>>& in) {
      return ref::grid_sample<double>(in[0], in[1], c.N, c.C, c.H, c.W, c.H, c.W, true);
    };
    const auto fi = test::finite_difference(ref, {image, flow}, 0, dy.data);
    const auto ff = test::finite_difference(ref, {image, flow}, 1, dy.data);
    for (KernelVariant v : kernel_variants()) {
      ScopedKernelVariant use(v);
      auto r = test::run_op({image, flow}, warp_op(), &dy.data);
      const std::string what =
          "tiled flow_warp backward " + image.shape.str() + " shift " + std::to_string(k.shift) + variant_tag(v);
      test::expect_close(r.grads[0], fi, 1e-5, 1e-5, what + " dimage");
      test::expect_close(r.grads[1], ff, 1e-5, 1e-5, what + " dflow");
      setenv("EPC_WARP_SCATTER", "1", 1);
      auto s = test::run_op({image, flow}, warp_op(), &dy.data);
      unsetenv("EPC_WARP_SCATTER");
      ASSERT_EQ(s.grads[0].size(), r.grads[0].size());
      EXPECT_EQ(std::memcmp(s.grads[0].data(), r.grads[0].data(), r.grads[0].size() * sizeof(float)), 0)
          << what << ": gather and scatter image gradients differ";
      EXPECT_EQ(std::memcmp(s.grads[1].data(), r.grads[1].data(), r.grads[1].size() * sizeof(float)), 0) << what;
    }
  }
}

// The texel-buffer kernels (the default where the device takes the tensors as texel buffers)
// and the storage-buffer kernels (the fallback: forced with EPC_WARP_SSBO=1, and taken by
// itself when the tensors exceed maxTexelBufferElements, lowered here with
// EPC_MAX_TEXEL_ELEMENTS) run the same arithmetic: forward, validity and both gradients agree
// bit for bit, on the tiled path (with blocks that go to the general kernel) and on the general
// path (W % 4 != 0), for flow_warp and grid_sample, under every variant (tiled and generic:
// the per-pixel general kernel, texel or storage buffers by the same rule).
void expect_same_bits(const std::vector<float>& a, const std::vector<float>& b, const std::string& what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(float)), 0) << what;
}

TEST(FlowWarp, TexelAndStorageBufferPathsAgreeBitwise) {
  struct Case { SampleCase c; bool flow; };
  const Case cases[] = {{{2, 3, 8, 16, 8, 16}, true}, {{2, 3, 7, 9, 7, 9}, true}, {{2, 3, 7, 9, 5, 11}, false},
                        {{1, 2, 8, 12, 11, 24}, false}};
  for (const auto& k : cases) {
    const auto& c = k.c;
    HostTensor image = random_tensor(Shape{c.N, c.C, c.H, c.W}, 130);
    HostTensor coords = k.flow ? smooth_flow(c.N, c.H, c.W, 0.4f, true) : random_coords(c.N, c.Ho, c.Wo, c.H, c.W, 131);
    HostTensor dy = random_tensor(Shape{c.N, c.C, c.Ho, c.Wo}, 132);
    for (KernelVariant v : kernel_variants()) {
      ScopedKernelVariant use(v);
      const std::string what = std::string(k.flow ? "flow_warp " : "grid_sample ") + image.shape.str() + variant_tag(v);
      auto texel_requests = [] {
        return test::ctx().kernels().requests("grid_sample_tile_texel") + test::ctx().kernels().requests("grid_sample_texel") +
               test::ctx().kernels().requests("grid_sample_bwd_coords_texel");
      };
      const size_t before = texel_requests();
      auto fwd = run_with_valid(image, coords, k.flow);
      auto bwd = test::run_op({image, coords}, k.flow ? warp_op() : grid_op(), &dy.data);
      ASSERT_GT(texel_requests(), before) << what << ": the default path uses the texel kernels";
      for (const auto& [var, val] : {std::pair{"EPC_WARP_SSBO", "1"}, std::pair{"EPC_MAX_TEXEL_ELEMENTS", "16"}}) {
        setenv(var, val, 1);
        const size_t texel_before = texel_requests();
        auto f = run_with_valid(image, coords, k.flow);
        auto b = test::run_op({image, coords}, k.flow ? warp_op() : grid_op(), &dy.data);
        unsetenv(var);
        const std::string w = what + " with " + var;
        EXPECT_EQ(texel_requests(), texel_before) << w << ": no texel kernel is recorded";
        expect_same_bits(f.first, fwd.first, w + ": output");
        expect_same_bits(f.second, fwd.second, w + ": valid");
        expect_same_bits(b.output, bwd.output, w + ": output (backward graph)");
        expect_same_bits(b.grads[0], bwd.grads[0], w + ": d image");
        expect_same_bits(b.grads[1], bwd.grads[1], w + ": d coords");
      }
    }
  }
}

TEST(GridSample, TiledPathMatchesReference) {
  // Smooth absolute coordinates (an affine map) on a W % 4 == 0 image, output larger than
  // the image and not a multiple of the block size.
  const int64_t N = 2, C = 3, H = 8, W = 12, Ho = 11, Wo = 24;
  HostTensor image = random_tensor(Shape{N, C, H, W}, 110);
  HostTensor coords{Shape{N, 2, Ho, Wo}, std::vector<float>(size_t(N * 2 * Ho * Wo))};
  for (int64_t n = 0; n < N; ++n)
    for (int64_t y = 0; y < Ho; ++y)
      for (int64_t x = 0; x < Wo; ++x) {
        coords.data[size_t(((n * 2) * Ho + y) * Wo + x)] = 0.52f * float(x) - 0.8f + 0.03f * float(y) + 0.1f * float(n);
        coords.data[size_t(((n * 2 + 1) * Ho + y) * Wo + x)] = 0.75f * float(y) - 0.6f - 0.02f * float(x);
      }
  std::vector<double> vref;
  auto yref = ref::grid_sample<double>(test::to_double(image.data), test::to_double(coords.data), N, C, H, W, Ho, Wo,
                                       false, &vref);
  for (KernelVariant v : kernel_variants()) {
    ScopedKernelVariant use(v);
    auto [y, valid] = run_with_valid(image, coords, false);
    test::expect_close(y, yref, 1e-6, 1e-6, "tiled grid_sample" + variant_tag(v));
    test::expect_close(valid, vref, 0, 0, "tiled grid_sample valid" + variant_tag(v));
  }
}

TEST(FlowWarp, IntegerFlowShiftsExactly) {
  // A constant flow (2, -1): out(x, y) = image(x + 2, y - 1) exactly where that is inside,
  // 0 elsewhere; valid marks exactly the pixels that came from inside.
  // W = 12 (a multiple of 4): the tiled forward; a constant flow fits its window everywhere.
  const int64_t N = 2, C = 3, H = 6, W = 12;
  HostTensor image = random_tensor(Shape{N, C, H, W}, 60);
  HostTensor flow{Shape{N, 2, H, W}, std::vector<float>(size_t(N * 2 * H * W))};
  for (int64_t n = 0; n < N; ++n)
    for (int64_t p = 0; p < H * W; ++p) {
      flow.data[size_t((n * 2) * H * W + p)] = 2.0f;
      flow.data[size_t((n * 2 + 1) * H * W + p)] = -1.0f;
    }
  for (KernelVariant v : kernel_variants()) {
    ScopedKernelVariant use(v);
    auto [y, valid] = run_with_valid(image, flow, true);
    for (int64_t n = 0; n < N; ++n)
      for (int64_t yy = 0; yy < H; ++yy)
        for (int64_t x = 0; x < W; ++x) {
          const bool inside = x + 2 <= W - 1 && yy - 1 >= 0;
          EXPECT_EQ(valid[size_t((n * H + yy) * W + x)], inside ? 1.0f : 0.0f) << x << "," << yy << variant_tag(v);
          for (int64_t c = 0; c < C; ++c) {
            const float expect = inside ? image.data[size_t(((n * C + c) * H + yy - 1) * W + x + 2)] : 0.0f;
            EXPECT_EQ(y[size_t(((n * C + c) * H + yy) * W + x)], expect) << x << "," << yy << "," << c << variant_tag(v);
          }
        }
  }
}

TEST(GridSample, NonFiniteCoordinatesSampleZeroWithZeroGradient) {
  // NaN, +-inf and a huge finite coordinate in x or y: the sample is 0, valid is 0, the
  // coordinate gradient is 0 and nothing reaches the image gradient (the one finite sample
  // at (1.5, 1.5) is the only contributor).
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  const std::vector<std::pair<float, float>> pts = {{nan, 1.5f}, {1.5f, nan}, {inf, 1.5f},  {1.5f, -inf},
                                                    {-inf, inf}, {1e30f, 1.5f}, {1.5f, -1e30f}, {1.5f, 1.5f}};
  const int64_t P = int64_t(pts.size());
  HostTensor coords{Shape{1, 2, 1, P}, std::vector<float>(size_t(2 * P))};
  for (int64_t i = 0; i < P; ++i) {
    coords.data[size_t(i)] = pts[size_t(i)].first;
    coords.data[size_t(P + i)] = pts[size_t(i)].second;
  }
  HostTensor image = random_tensor(Shape{1, 2, 4, 4}, 70);
  HostTensor dy = random_tensor(Shape{1, 2, 1, P}, 71);
  for (KernelVariant v : kernel_variants()) {
    ScopedKernelVariant use(v);
    auto [y, valid] = run_with_valid(image, coords, false);
    auto r = test::run_op({image, coords}, grid_op(), &dy.data);
    for (int64_t i = 0; i + 1 < P; ++i) {
      EXPECT_EQ(valid[size_t(i)], 0.0f) << i << variant_tag(v);
      for (int64_t c = 0; c < 2; ++c) EXPECT_EQ(r.output[size_t(c * P + i)], 0.0f) << i << variant_tag(v);
      EXPECT_EQ(r.grads[1][size_t(i)], 0.0f) << i << variant_tag(v);
      EXPECT_EQ(r.grads[1][size_t(P + i)], 0.0f) << i << variant_tag(v);
    }
    EXPECT_EQ(valid[size_t(P - 1)], 1.0f) << variant_tag(v);
    // Image gradient: only the taps of (1.5, 1.5), each with weight 1/4.
    for (int64_t c = 0; c < 2; ++c)
      for (int64_t q = 0; q < 16; ++q) {
        const bool tap = (q / 4 == 1 || q / 4 == 2) && (q % 4 == 1 || q % 4 == 2);
        EXPECT_NEAR(r.grads[0][size_t(c * 16 + q)], tap ? 0.25 * dy.data[size_t(c * P + P - 1)] : 0.0, 1e-7)
            << c << "," << q << variant_tag(v);
      }
  }
}

TEST(GridSample, NonFiniteUpstreamGradientPoisonsTheImageGradient) {
  // A NaN in dy cannot be represented in fixed point: the whole image gradient becomes NaN
  // (rather than silently dropping it).
  HostTensor image = random_tensor(Shape{1, 1, 3, 3}, 80);
  HostTensor coords = random_coords(1, 2, 2, 3, 3, 81);
  std::vector<float> dy = {0.5f, std::numeric_limits<float>::quiet_NaN(), 0.25f, 1.0f};
  for (KernelVariant v : kernel_variants()) {
    ScopedKernelVariant use(v);
    auto r = test::run_op({image, coords}, grid_op(), &dy, {true, false});
    for (float x : r.grads[0]) EXPECT_TRUE(std::isnan(x)) << variant_tag(v);
  }
}

TEST(GridSample, ReplaysAreBitwiseIdentical) {
  // Many outputs land on few image pixels, so the atomics race; the fixed-point sums must
  // still give the same bits.
  HostTensor image = random_tensor(Shape{2, 3, 5, 6}, 90);
  HostTensor coords = random_tensor(Shape{2, 2, 24, 24}, 91, 0.5f, 3.5f);
  HostTensor dy = random_tensor(Shape{2, 3, 24, 24}, 92);
  HostTensor flow = random_flow(2, 5, 6, 3.0f, 93);
  HostTensor dyw = random_tensor(Shape{2, 3, 5, 6}, 94);
  for (KernelVariant v : kernel_variants()) {
    ScopedKernelVariant use(v);
    test::expect_bitwise_replay({image, coords}, grid_op(), &dy.data, "grid_sample" + variant_tag(v));
    test::expect_bitwise_replay({image, flow}, warp_op(), &dyw.data, "flow_warp" + variant_tag(v));
  }
}

// The variants run the same arithmetic per pixel (sampling, coordinate gradient: the same
// expressions, channels in order) and the same integer sums for the image gradient (the
// gather of lanes8 and the scatter of tiled / generic add the same fixed-point contributions,
// in an order that integer addition does not see): forward, validity and both gradients have
// the same bits under every variant. Cases: lanes8's tiled path with blocks that go to the
// fallback (step), the general path (W % 4 != 0), grid_sample with a larger output, and a
// non-finite coordinate.
TEST(FlowWarp, VariantsAgreeBitwise) {
  struct Case { SampleCase c; bool flow; };
  const Case cases[] = {{{2, 3, 8, 16, 8, 16}, true}, {{1, 5, 7, 36, 7, 36}, true}, {{2, 3, 7, 9, 7, 9}, true},
                        {{2, 3, 7, 9, 5, 11}, false}, {{1, 2, 8, 12, 11, 24}, false}};
  for (const auto& k : cases) {
    const auto& c = k.c;
    HostTensor image = random_tensor(Shape{c.N, c.C, c.H, c.W}, 140);
    HostTensor coords = k.flow ? smooth_flow(c.N, c.H, c.W, -1.3f, true) : random_coords(c.N, c.Ho, c.Wo, c.H, c.W, 141);
    coords.data[3] = std::numeric_limits<float>::quiet_NaN();
    HostTensor dy = random_tensor(Shape{c.N, c.C, c.Ho, c.Wo}, 142);
    std::map<KernelVariant, std::pair<std::pair<std::vector<float>, std::vector<float>>, test::OpResult>> results;
    for (KernelVariant v : kernel_variants()) {
      ScopedKernelVariant use(v);
      results[v] = {run_with_valid(image, coords, k.flow),
                    test::run_op({image, coords}, k.flow ? warp_op() : grid_op(), &dy.data)};
    }
    const auto& [v0, r0] = *results.begin();
    for (const auto& [v, r] : results) {
      const std::string w = std::string(k.flow ? "flow_warp " : "grid_sample ") + image.shape.str() + ":" +
                            variant_tag(v) + " vs" + variant_tag(v0);
      expect_same_bits(r.first.first, r0.first.first, w + ": output");
      expect_same_bits(r.first.second, r0.first.second, w + ": valid");
      expect_same_bits(r.second.grads[0], r0.second.grads[0], w + ": d image");
      expect_same_bits(r.second.grads[1], r0.second.grads[1], w + ": d coords");
    }
  }
}

// max |dy| below 2^-97: the fixed-point scale 2^e is capped at 2^126 (a float on the gather
// path), on the scatter path too, so gather and scatter still agree bit for bit.
TEST(GridSample, TinyUpstreamGradientGivesTheSameBitsOnEveryPath) {
  HostTensor image = random_tensor(Shape{1, 3, 6, 8}, 170);
  HostTensor coords = random_coords(1, 5, 9, 6, 8, 171);
  HostTensor dy = random_tensor(Shape{1, 3, 5, 9}, 172);
  for (float& x : dy.data) x *= 1e-33f;
  std::vector<std::pair<std::string, std::vector<float>>> grads;
  for (KernelVariant v : kernel_variants()) {
    ScopedKernelVariant use(v);
    grads.emplace_back(variant_tag(v), test::run_op({image, coords}, grid_op(), &dy.data, {true, false}).grads[0]);
    setenv("EPC_WARP_SCATTER", "1", 1);
    grads.emplace_back(variant_tag(v) + " scatter", test::run_op({image, coords}, grid_op(), &dy.data, {true, false}).grads[0]);
    unsetenv("EPC_WARP_SCATTER");
  }
  double mx = 0;
  for (float x : grads[0].second) mx = std::max(mx, double(std::fabs(x)));
  EXPECT_GT(mx, 0.0);
  for (const auto& [name, gr] : grads) expect_same_bits(gr, grads[0].second, "d image:" + name + " vs" + grads[0].first);
}

// A second use of the same image and flow: the second backward adds into both gradients
// (accumulate), so they are exactly twice those of one use (x + x = 2x in float, the fixed
// point conversion writes then adds the same value).
TEST(FlowWarp, SecondUseAccumulatesGradients) {
  const SampleCase c{2, 3, 8, 16, 8, 16};
  HostTensor image = random_tensor(Shape{c.N, c.C, c.H, c.W}, 150);
  HostTensor flow = smooth_flow(c.N, c.H, c.W, 0.4f, true);
  HostTensor dy = random_tensor(Shape{c.N, c.C, c.H, c.W}, 151);
  auto twice = [](Graph& g, const std::vector<Tensor>& in) {
    return ops::add(g, ops::flow_warp(g, in[0], in[1]), ops::flow_warp(g, in[0], in[1]));
  };
  for (KernelVariant v : kernel_variants()) {
    ScopedKernelVariant use(v);
    auto once = test::run_op({image, flow}, warp_op(), &dy.data);
    auto r = test::run_op({image, flow}, twice, &dy.data);
    for (size_t which = 0; which < 2; ++which) {
      std::vector<float> doubled = once.grads[which];
      for (float& x : doubled) x *= 2.0f;
      expect_same_bits(r.grads[which], doubled, std::string(which ? "d flow" : "d image") + " of two uses" + variant_tag(v));
    }
  }
}

// Which kernels each variant records for a flow_warp whose widths allow lanes8's tiled path:
// lanes8 the tiled kernels and the gather over inverse tap lists (and the general kernels for
// the fallback blocks); tiled and generic the per-pixel general kernels and the atomic
// scatter, none of lanes8's own.
TEST(FlowWarp, VariantsRecordTheirKernels) {
  const std::vector<std::string> lanes8 = {"grid_sample_tile_texel", "grid_sample_bwd_count", "grid_sample_bwd_scan",
                                           "grid_sample_bwd_transpose", "grid_sample_bwd_gather"};
  const std::vector<std::string> gpu = {"grid_sample_bwd_prep", "grid_sample_bwd_image", "grid_sample_bwd_convert"};
  const std::vector<std::string> both = {"grid_sample_texel", "grid_sample_bwd_coords_texel"};
  const SampleCase c{1, 3, 8, 16, 8, 16};
  HostTensor image = random_tensor(Shape{c.N, c.C, c.H, c.W}, 160);
  HostTensor flow = smooth_flow(c.N, c.H, c.W, 0.4f, false);
  HostTensor dy = random_tensor(Shape{c.N, c.C, c.H, c.W}, 161);
  for (KernelVariant v : kernel_variants()) {
    ScopedKernelVariant use(v);
    std::map<std::string, size_t> before;
    for (const auto* list : {&lanes8, &gpu, &both})
      for (const auto& k : *list) before[k] = test::ctx().kernels().requests(k);
    before["grid_sample_tile"] = test::ctx().kernels().requests("grid_sample_tile");
    test::run_op({image, flow}, warp_op(), &dy.data);
    std::vector<std::string> own = v == KernelVariant::Lanes8 ? lanes8 : gpu;
    own.insert(own.end(), both.begin(), both.end());
    for (const auto& [k, n] : before) {
      if (std::find(own.begin(), own.end(), k) != own.end())
        EXPECT_GT(test::ctx().kernels().requests(k), n) << k << " under" << variant_tag(v);
      else
        EXPECT_EQ(test::ctx().kernels().requests(k), n) << k << " under" << variant_tag(v);
    }
  }
}

TEST(GridSample, BadInputsThrowAndRecordNothing) {
  for (KernelVariant v : kernel_variants()) {
    ScopedKernelVariant use(v);
    Graph g(test::ctx());
    Tensor image = g.input(Shape{2, 3, 8, 8}, "image");
    Tensor coords3 = g.input(Shape{2, 3, 4, 4}, "coords3");
    Tensor coords_b = g.input(Shape{1, 2, 4, 4}, "coords_b");
    Tensor rank3 = g.input(Shape{2, 4, 4}, "rank3");
    Tensor flow_hw = g.input(Shape{2, 2, 8, 7}, "flow_hw");
    const size_t before = g.rec().command_count();
    expect_error([&] { ops::grid_sample(g, image, coords3); }, {"grid_sample", "[2, 3, 8, 8]", "[2, 3, 4, 4]"});
    expect_error([&] { ops::grid_sample(g, image, coords_b); }, {"grid_sample", "[2, 3, 8, 8]", "[1, 2, 4, 4]"});
    expect_error([&] { ops::grid_sample(g, image, rank3); }, {"grid_sample", "[2, 4, 4]"});
    expect_error([&] { ops::flow_warp(g, image, flow_hw); }, {"flow_warp", "[2, 3, 8, 8]", "[2, 2, 8, 7]"});
    expect_error([&] { ops::flow_warp(g, rank3, flow_hw); }, {"flow_warp", "[2, 4, 4]"});
    EXPECT_THROW(ops::flow_warp(g, image, Tensor()), Error);
    EXPECT_EQ(g.rec().command_count(), before);
    EXPECT_FALSE(g.rec().poisoned());
  }
}

}  // namespace
}  // namespace epc

