// grid_sample / flow_warp: forward vs the CPU reference (sample values and validity mask),
// backward vs central finite differences of the double-precision reference (image and
// coordinates / flow), exact integer shifts, non-finite coordinates, bitwise replay of the
// fixed-point atomic image gradient, and bad inputs.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <random>

#include "engine/error.hpp"
#include "engine/kernel.hpp"
#include "engine/ops/warp.hpp"
#include "tests/reference/warp_ref.hpp"
#include "tests/support/op_harness.hpp"
#include "tests/support/test_env.hpp"

namespace epc {
namespace {

using test::HostTensor;
using test::random_tensor;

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

// Runs op (grid_sample or flow_warp, with a validity mask) and returns output and mask.
std::pair<std::vector<float>, std::vector<float>> run_with_valid(const HostTensor& image, const HostTensor& coords,
                                                                 bool flow) {
  Graph g(test::ctx());
  Tensor im = g.input(image.shape, "image"), cd = g.input(coords.shape, flow ? "flow" : "coords");
  Tensor valid;
  Tensor y = flow ? ops::flow_warp(g, im, cd, &valid) : ops::grid_sample(g, im, cd, &valid);
  EXPECT_TRUE(valid.defined());
  g.fetch(y);
  g.fetch(valid);
  g.set_input(im, image.data);
  g.set_input(cd, coords.data);
  g.run();
  return {g.read(y), g.read(valid)};
}

TEST(GridSample, ForwardMatchesReference) {
  for (const auto& c : kGrid) {
    HostTensor image = random_tensor(Shape{c.N, c.C, c.H, c.W}, 1);
    HostTensor coords = random_coords(c.N, c.Ho, c.Wo, c.H, c.W, 2);
    auto [y, valid] = run_with_valid(image, coords, false);
    std::vector<double> vref;
    auto yref = ref::grid_sample<double>(test::to_double(image.data), test::to_double(coords.data), c.N, c.C, c.H, c.W,
                                         c.Ho, c.Wo, false, &vref);
    const std::string what = "grid_sample " + image.shape.str() + " at " + coords.shape.str();
    // Four float products and sums of values in [-1, 1] with weights in [0, 1]: a few ulp.
    test::expect_close(y, yref, 1e-6, 1e-6, what);
    test::expect_close(valid, vref, 0, 0, what + " valid");
  }
}

TEST(FlowWarp, ForwardMatchesReference) {
  for (const auto& c : {SampleCase{2, 3, 7, 9, 7, 9}, SampleCase{1, 4, 6, 8, 6, 8}, SampleCase{3, 5, 5, 3, 5, 3}}) {
    HostTensor image = random_tensor(Shape{c.N, c.C, c.H, c.W}, 3);
    HostTensor flow = random_flow(c.N, c.H, c.W, 2.0f, 4);
    auto [y, valid] = run_with_valid(image, flow, true);
    std::vector<double> vref;
    auto yref = ref::grid_sample<double>(test::to_double(image.data), test::to_double(flow.data), c.N, c.C, c.H, c.W,
                                         c.H, c.W, true, &vref, true);
    const std::string what = "flow_warp " + image.shape.str();
    test::expect_close(y, yref, 1e-6, 1e-6, what);
    test::expect_close(valid, vref, 0, 0, what + " valid");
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
  auto r = test::run_op({image, coords}, flow ? warp_op() : grid_op(), &dy.data);
  auto ref = [&](const std::vector<std::vector<double>>& in) {
    return ref::grid_sample<double>(in[0], in[1], c.N, c.C, c.H, c.W, c.Ho, c.Wo, flow);
  };
  const std::string what = std::string(flow ? "flow_warp " : "grid_sample ") + image.shape.str() + " " + coords.shape.str();
  test::expect_close(r.grads[0], test::finite_difference(ref, {image, coords}, 0, dy.data), 1e-5, 1e-5, what + " dimage");
  test::expect_close(r.grads[1], test::finite_difference(ref, {image, coords}, 1, dy.data), 1e-5, 1e-5,
                     what + (flow ? " dflow" : " dcoords"));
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
  auto r = test::run_op({image, coords}, grid_op(), &dy.data, {true, false});
  auto ref = [&](const std::vector<std::vector<double>>& in) {
    return ref::grid_sample<double>(in[0], in[1], c.N, c.C, c.H, c.W, c.Ho, c.Wo, false);
  };
  // 256 contributions per tap: fixed-point error <= 256 * 2^-30, float rounding of sums ~100.
  test::expect_close(r.grads[0], test::finite_difference(ref, {image, coords}, 0, dy.data), 1e-5, 1e-6,
                     "contended image gradient");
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
    auto [y, valid] = run_with_valid(image, flow, true);
    std::vector<double> vref;
    auto yref = ref::grid_sample<double>(test::to_double(image.data), test::to_double(flow.data), c.N, c.C, c.H, c.W,
                                         c.H, c.W, true, &vref, true);
    const std::string what = "tiled flow_warp " + image.shape.str() + " shift " + std::to_string(k.shift);
    test::expect_close(y, yref, 1e-6, 1e-6, what);
    test::expect_close(valid, vref, 0, 0, what + " valid");
  }
}

// The backward on the same smooth flows: the flow gradient takes the tiled kernel
// (grid_sample_tile.comp, BWD) for blocks that fit and the general kernel's LIST mode for the
// rest (the step); the image gradient goes through the gather over inverse tap lists, and,
// with EPC_WARP_SCATTER set, through the fixed-point atomic scatter, which must give the same
// bits. (A smooth flow puts a sample within h = 1e-5 of a cell border with probability
// ~1e-4 per pixel; none of these do.)
TEST(FlowWarp, TiledBackwardMatchesFiniteDifferences) {
  struct Case { SampleCase c; float shift; bool step; };
  const Case cases[] = {{{2, 3, 9, 20, 9, 20}, 0.4f, false}, {{1, 4, 7, 36, 7, 36}, -5.3f, false},
                        {{2, 2, 8, 16, 8, 16}, 2.2f, true}};
  for (const auto& k : cases) {
    const auto& c = k.c;
    HostTensor image = random_tensor(Shape{c.N, c.C, c.H, c.W}, 120);
    HostTensor flow = smooth_flow(c.N, c.H, c.W, k.shift, k.step);
    HostTensor dy = random_tensor(Shape{c.N, c.C, c.H, c.W}, 121);
    auto r = test::run_op({image, flow}, warp_op(), &dy.data);
    auto ref = [&](const std::vector<std::vector<double>>& in) {
      return ref::grid_sample<double>(in[0], in[1], c.N, c.C, c.H, c.W, c.H, c.W, true);
    };
    const std::string what = "tiled flow_warp backward " + image.shape.str() + " shift " + std::to_string(k.shift);
    test::expect_close(r.grads[0], test::finite_difference(ref, {image, flow}, 0, dy.data), 1e-5, 1e-5, what + " dimage");
    test::expect_close(r.grads[1], test::finite_difference(ref, {image, flow}, 1, dy.data), 1e-5, 1e-5, what + " dflow");
    setenv("EPC_WARP_SCATTER", "1", 1);
    auto s = test::run_op({image, flow}, warp_op(), &dy.data);
    unsetenv("EPC_WARP_SCATTER");
    ASSERT_EQ(s.grads[0].size(), r.grads[0].size());
    EXPECT_EQ(std::memcmp(s.grads[0].data(), r.grads[0].data(), r.grads[0].size() * sizeof(float)), 0)
        << what << ": gather and scatter image gradients differ";
    EXPECT_EQ(std::memcmp(s.grads[1].data(), r.grads[1].data(), r.grads[1].size() * sizeof(float)), 0) << what;
  }
}

// The texel-buffer kernels (the default where the device takes the tensors as texel buffers)
// and the storage-buffer kernels (the fallback: forced with EPC_WARP_SSBO=1, and taken by
// itself when the tensors exceed maxTexelBufferElements, lowered here with
// EPC_MAX_TEXEL_ELEMENTS) run the same arithmetic: forward, validity and both gradients agree
// bit for bit, on the tiled path (with blocks that go to the general kernel) and on the general
// path (W % 4 != 0), for flow_warp and grid_sample.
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
    const std::string what = std::string(k.flow ? "flow_warp " : "grid_sample ") + image.shape.str();
    auto texel_requests = [] {
      return test::ctx().kernels().requests("grid_sample_tile_texel") + test::ctx().kernels().requests("grid_sample_texel");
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
  auto [y, valid] = run_with_valid(image, coords, false);
  std::vector<double> vref;
  auto yref = ref::grid_sample<double>(test::to_double(image.data), test::to_double(coords.data), N, C, H, W, Ho, Wo,
                                       false, &vref);
  test::expect_close(y, yref, 1e-6, 1e-6, "tiled grid_sample");
  test::expect_close(valid, vref, 0, 0, "tiled grid_sample valid");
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
  auto [y, valid] = run_with_valid(image, flow, true);
  for (int64_t n = 0; n < N; ++n)
    for (int64_t yy = 0; yy < H; ++yy)
      for (int64_t x = 0; x < W; ++x) {
        const bool inside = x + 2 <= W - 1 && yy - 1 >= 0;
        EXPECT_EQ(valid[size_t((n * H + yy) * W + x)], inside ? 1.0f : 0.0f) << x << "," << yy;
        for (int64_t c = 0; c < C; ++c) {
          const float expect = inside ? image.data[size_t(((n * C + c) * H + yy - 1) * W + x + 2)] : 0.0f;
          EXPECT_EQ(y[size_t(((n * C + c) * H + yy) * W + x)], expect) << x << "," << yy << "," << c;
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
  auto [y, valid] = run_with_valid(image, coords, false);
  HostTensor dy = random_tensor(Shape{1, 2, 1, P}, 71);
  auto r = test::run_op({image, coords}, grid_op(), &dy.data);
  for (int64_t i = 0; i + 1 < P; ++i) {
    EXPECT_EQ(valid[size_t(i)], 0.0f) << i;
    for (int64_t c = 0; c < 2; ++c) EXPECT_EQ(r.output[size_t(c * P + i)], 0.0f) << i;
    EXPECT_EQ(r.grads[1][size_t(i)], 0.0f) << i;
    EXPECT_EQ(r.grads[1][size_t(P + i)], 0.0f) << i;
  }
  EXPECT_EQ(valid[size_t(P - 1)], 1.0f);
  // Image gradient: only the taps of (1.5, 1.5), each with weight 1/4.
  for (int64_t c = 0; c < 2; ++c)
    for (int64_t q = 0; q < 16; ++q) {
      const bool tap = (q / 4 == 1 || q / 4 == 2) && (q % 4 == 1 || q % 4 == 2);
      EXPECT_NEAR(r.grads[0][size_t(c * 16 + q)], tap ? 0.25 * dy.data[size_t(c * P + P - 1)] : 0.0, 1e-7) << c << "," << q;
    }
}

TEST(GridSample, NonFiniteUpstreamGradientPoisonsTheImageGradient) {
  // A NaN in dy cannot be represented in fixed point: the whole image gradient becomes NaN
  // (rather than silently dropping it).
  HostTensor image = random_tensor(Shape{1, 1, 3, 3}, 80);
  HostTensor coords = random_coords(1, 2, 2, 3, 3, 81);
  std::vector<float> dy = {0.5f, std::numeric_limits<float>::quiet_NaN(), 0.25f, 1.0f};
  auto r = test::run_op({image, coords}, grid_op(), &dy, {true, false});
  for (float v : r.grads[0]) EXPECT_TRUE(std::isnan(v));
}

TEST(GridSample, ReplaysAreBitwiseIdentical) {
  // Many outputs land on few image pixels, so the atomics race; the fixed-point sums must
  // still give the same bits.
  HostTensor image = random_tensor(Shape{2, 3, 5, 6}, 90);
  HostTensor coords = random_tensor(Shape{2, 2, 24, 24}, 91, 0.5f, 3.5f);
  HostTensor dy = random_tensor(Shape{2, 3, 24, 24}, 92);
  test::expect_bitwise_replay({image, coords}, grid_op(), &dy.data, "grid_sample");
  HostTensor flow = random_flow(2, 5, 6, 3.0f, 93);
  HostTensor dyw = random_tensor(Shape{2, 3, 5, 6}, 94);
  test::expect_bitwise_replay({image, flow}, warp_op(), &dyw.data, "flow_warp");
}

void expect_error(const std::function<void()>& f, const std::vector<std::string>& parts) {
  try {
    f();
    ADD_FAILURE() << "accepted";
  } catch (const Error& e) {
    for (const auto& p : parts) EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
  }
}

TEST(GridSample, BadInputsThrowAndRecordNothing) {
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

}  // namespace
}  // namespace epc

