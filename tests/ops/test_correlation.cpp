// Correlation (PWC-Net cost volume): forward vs the CPU reference, backward vs central finite
// differences of the double-precision reference and vs the analytic reference, the
// zero-displacement identity, bitwise replay, bitwise agreement of the kernel variants, and
// bad inputs. Every test runs under each kernel variant the device supports (lanes8, tiled,
// generic on lavapipe).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <map>

#include "engine/error.hpp"
#include "engine/kernel.hpp"
#include "engine/ops/correlation.hpp"
#include "tests/reference/correlation_ref.hpp"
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

struct CorrCase {
  Shape shape;
  int d;
};
std::string case_name(const CorrCase& c) { return "correlation " + c.shape.str() + " d=" + std::to_string(c.d); }

// Odd sizes, batch > 1, channels not multiples of 4 nor of the tiled kernels' channel chunk
// (8, or 4 at d = 8), widths that are (vec4 window loads) and are not (scalar window loads)
// multiples of 4, images smaller than the displacement range, several lanes8 tiles (4 x 8
// pixels) per row and column, and several tiled-kernel tiles (32 x 8) with partial last ones
// (37 x 10). d = 4 (PWC-Net) on both lanes8 load paths, d = 0, 1 and 8 (the tiled kernels'
// forward in 4 passes of displacement rows, backward in 4 register row chunks). Every (d,
// variant, path) is a separately compiled pipeline, so the set is kept small.
const CorrCase kForward[] = {
    {Shape{2, 3, 7, 13}, 4}, {Shape{1, 5, 9, 16}, 4}, {Shape{3, 2, 5, 6}, 4},  {Shape{1, 6, 3, 3}, 4},
    {Shape{2, 4, 11, 20}, 4}, {Shape{1, 7, 6, 9}, 1}, {Shape{1, 11, 10, 37}, 4}, {Shape{2, 3, 5, 7}, 0},
    {Shape{1, 9, 9, 35}, 8},  {Shape{1, 2, 4, 5}, 8},
};

test::DeviceOp corr_op(int d) {
  return [d](Graph& g, const std::vector<Tensor>& in) { return ops::correlation(g, in[0], in[1], d); };
}

std::vector<double> corr_ref(const std::vector<std::vector<double>>& in, const Shape& s, int d) {
  return ref::correlation<double>(in[0], in[1], s[0], s[1], s[2], s[3], d);
}

HostTensor random_dy(const CorrCase& c, uint32_t seed) {
  const int64_t D = 2 * c.d + 1;
  return random_tensor(Shape{c.shape[0], D * D, c.shape[2], c.shape[3]}, seed);
}

template <class V, class T>
bool contains(const V& v, const T& x) {
  return std::find(v.begin(), v.end(), x) != v.end();
}

void expect_same_bits(const std::vector<float>& a, const std::vector<float>& b, const std::string& what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(float)), 0) << what;
}

TEST(Correlation, ForwardMatchesReference) {
  for (const auto& c : kForward) {
    HostTensor a = random_tensor(c.shape, 1), b = random_tensor(c.shape, 2);
    const auto ref = corr_ref({test::to_double(a.data), test::to_double(b.data)}, c.shape, c.d);
    const int64_t D = 2 * c.d + 1;
    for (KernelVariant v : kernel_variants()) {
      ScopedKernelVariant use(v);
      auto r = test::run_op({a, b}, corr_op(c.d));
      EXPECT_EQ(r.shape, (Shape{c.shape[0], D * D, c.shape[2], c.shape[3]}));
      // A float32 dot product of C <= 11 products of numbers in [-1, 1], times 1/C: the
      // rounding is below 11 * 2^-24 absolute; 1e-6 leaves a margin.
      test::expect_close(r.output, ref, 1e-6, 1e-6, case_name(c) + variant_tag(v));
    }
  }
}

TEST(Correlation, BackwardMatchesFiniteDifferences) {
  // The op is bilinear in (a, b), so central differences are exact up to rounding (h = 1e-5
  // on the double reference: ~1e-11). The device gradient sums up to 289 float products per
  // element: 1e-5 absolute / relative covers that rounding. The differences are computed
  // once per case and compared with every variant.
  const CorrCase cases[] = {
      {Shape{2, 3, 6, 9}, 4}, {Shape{1, 5, 5, 8}, 4}, {Shape{1, 3, 5, 6}, 1}, {Shape{2, 2, 3, 5}, 0}, {Shape{1, 2, 4, 7}, 8}};
  for (const auto& c : cases) {
    HostTensor a = random_tensor(c.shape, 3), b = random_tensor(c.shape, 4);
    HostTensor dy = random_dy(c, 5);
    auto ref = [&](const std::vector<std::vector<double>>& in) { return corr_ref(in, c.shape, c.d); };
    const auto fa = test::finite_difference(ref, {a, b}, 0, dy.data), fb = test::finite_difference(ref, {a, b}, 1, dy.data);
    for (KernelVariant v : kernel_variants()) {
      ScopedKernelVariant use(v);
      auto r = test::run_op({a, b}, corr_op(c.d), &dy.data);
      test::expect_close(r.grads[0], fa, 1e-5, 1e-5, case_name(c) + variant_tag(v) + " da");
      test::expect_close(r.grads[1], fb, 1e-5, 1e-5, case_name(c) + variant_tag(v) + " db");
    }
  }
}

TEST(Correlation, BackwardMatchesReference) {
  // Shapes too large for finite differences: tails of every tile size, channel chunks with a
  // remainder, d = 8 (register row chunks), against the analytic gradient (itself checked
  // against finite differences on the small case first).
  const CorrCase small{Shape{1, 2, 3, 4}, 2};
  {
    HostTensor a = random_tensor(small.shape, 20), b = random_tensor(small.shape, 21), dy = random_dy(small, 22);
    std::vector<double> da, db;
    ref::correlation_backward<double>(test::to_double(a.data), test::to_double(b.data), test::to_double(dy.data), 1, 2,
                                      3, 4, 2, da, db);
    auto ref = [&](const std::vector<std::vector<double>>& in) { return corr_ref(in, small.shape, small.d); };
    const auto fa = test::finite_difference(ref, {a, b}, 0, dy.data), fb = test::finite_difference(ref, {a, b}, 1, dy.data);
    for (size_t i = 0; i < da.size(); ++i) {
      EXPECT_NEAR(da[i], fa[i], 1e-8) << i;
      EXPECT_NEAR(db[i], fb[i], 1e-8) << i;
    }
  }
  const CorrCase cases[] = {{Shape{1, 11, 10, 37}, 4}, {Shape{2, 9, 9, 35}, 8}, {Shape{1, 13, 9, 33}, 1}};
  for (const auto& c : cases) {
    const Shape& s = c.shape;
    HostTensor a = random_tensor(s, 23), b = random_tensor(s, 24), dy = random_dy(c, 25);
    std::vector<double> da, db;
    ref::correlation_backward<double>(test::to_double(a.data), test::to_double(b.data), test::to_double(dy.data), s[0],
                                      s[1], s[2], s[3], c.d, da, db);
    for (KernelVariant v : kernel_variants()) {
      ScopedKernelVariant use(v);
      auto r = test::run_op({a, b}, corr_op(c.d), &dy.data);
      test::expect_close(r.grads[0], da, 1e-5, 1e-5, case_name(c) + variant_tag(v) + " da");
      test::expect_close(r.grads[1], db, 1e-5, 1e-5, case_name(c) + variant_tag(v) + " db");
    }
  }
}

TEST(Correlation, SameTensorOnBothSidesAccumulates) {
  // correlation(a, a): da and db land in one gradient (written, then accumulated).
  const Shape s{1, 3, 5, 8};
  HostTensor a = random_tensor(s, 6);
  HostTensor dy = random_tensor(Shape{1, 81, 5, 8}, 7);
  auto ref = [&](const std::vector<std::vector<double>>& in) {
    return ref::correlation<double>(in[0], in[0], 1, 3, 5, 8, 4);
  };
  const auto fd = test::finite_difference(ref, {a}, 0, dy.data);
  for (KernelVariant v : kernel_variants()) {
    ScopedKernelVariant use(v);
    auto r = test::run_op({a}, [](Graph& g, const std::vector<Tensor>& in) { return ops::correlation(g, in[0], in[0], 4); },
                          &dy.data);
    test::expect_close(r.grads[0], fd, 1e-5, 1e-5, "d corr(a, a) / da" + variant_tag(v));
  }
}

TEST(Correlation, SelfCorrelationPeaksAtZeroDisplacement) {
  // Positive random features normalised to unit length per pixel: corr(a, a) at zero
  // displacement is |a(p)|^2 / C = 1 / C, at any other (a(p) . a(p + delta)) / C < 1 / C
  // (Cauchy-Schwarz, strict for distinct random vectors), and 0 outside the image.
  const Shape s{2, 6, 9, 12};
  HostTensor a = random_tensor(s, 8, 0.05f, 1.0f);
  const int64_t P = s[2] * s[3];
  for (int64_t n = 0; n < s[0]; ++n)
    for (int64_t p = 0; p < P; ++p) {
      double norm = 0;
      for (int64_t c = 0; c < s[1]; ++c) norm += std::pow(a.data[size_t((n * s[1] + c) * P + p)], 2);
      for (int64_t c = 0; c < s[1]; ++c) a.data[size_t((n * s[1] + c) * P + p)] /= float(std::sqrt(norm));
    }
  for (KernelVariant v : kernel_variants()) {
    ScopedKernelVariant use(v);
    auto r =
        test::run_op({a}, [](Graph& g, const std::vector<Tensor>& in) { return ops::correlation(g, in[0], in[0], 4); });
    const int64_t K = 81, centre = K / 2;
    int64_t bad = 0;
    for (int64_t n = 0; n < s[0]; ++n)
      for (int64_t p = 0; p < P; ++p) {
        const float peak = r.output[size_t((n * K + centre) * P + p)];
        EXPECT_NEAR(peak, 1.0 / 6.0, 1e-6) << variant_tag(v);
        for (int64_t k = 0; k < K; ++k)
          if (k != centre && !(r.output[size_t((n * K + k) * P + p)] < peak)) ++bad;
      }
    EXPECT_EQ(bad, 0) << "displacements at least as large as zero displacement" << variant_tag(v);
  }
}

TEST(Correlation, ReplaysAreBitwiseIdentical) {
  const Shape s{2, 5, 9, 13};
  HostTensor a = random_tensor(s, 9), b = random_tensor(s, 10);
  HostTensor dy = random_tensor(Shape{2, 81, 9, 13}, 11);
  for (KernelVariant v : kernel_variants()) {
    ScopedKernelVariant use(v);
    test::expect_bitwise_replay({a, b}, corr_op(4), &dy.data, "correlation d=4" + variant_tag(v));
  }
}

// Every variant sums in the same order (channels in order for the forward; source-offset rows
// in order, columns in order within a row, for the gradients: common/correlation_gpu.glsl),
// so forward and both gradients have the same bits under each variant, for every d and with
// tiles, chunks and passes that do not divide the shape. The tiled kernels also with another
// tile shape (16 x 16, EPC_CORR_TILED_TUNE).
TEST(Correlation, VariantsAgreeBitwise) {
  const CorrCase cases[] = {{Shape{2, 11, 10, 37}, 4}, {Shape{1, 9, 9, 35}, 8}, {Shape{1, 3, 6, 9}, 1},
                            {Shape{2, 5, 3, 7}, 0},    {Shape{1, 6, 18, 40}, 4}};
  for (const auto& c : cases) {
    HostTensor a = random_tensor(c.shape, 30), b = random_tensor(c.shape, 31), dy = random_dy(c, 32);
    std::map<std::string, test::OpResult> results;
    for (KernelVariant v : kernel_variants()) {
      ScopedKernelVariant use(v);
      results[kernel_variant_name(v)] = test::run_op({a, b}, corr_op(c.d), &dy.data);
      if (v == KernelVariant::Tiled) {
        setenv("EPC_CORR_TILED_TUNE", "16,16", 1);
        results["tiled 16x16"] = test::run_op({a, b}, corr_op(c.d), &dy.data);
        unsetenv("EPC_CORR_TILED_TUNE");
      }
    }
    const auto& [first_name, first] = *results.begin();
    for (const auto& [name, r] : results) {
      const std::string what = case_name(c) + ": " + name + " vs " + first_name;
      expect_same_bits(r.output, first.output, what + " output");
      expect_same_bits(r.grads[0], first.grads[0], what + " da");
      expect_same_bits(r.grads[1], first.grads[1], what + " db");
    }
  }
}

// Under each variant, the op records that variant's kernels and no other's.
TEST(Correlation, VariantsRecordTheirKernels) {
  const std::map<KernelVariant, std::vector<std::string>> kernels = {
      {KernelVariant::Lanes8, {"correlation_texel", "correlation_bwd_a", "correlation_bwd_b"}},
      {KernelVariant::Tiled, {"correlation_tiled", "correlation_tiled_bwd_a", "correlation_tiled_bwd_b"}},
      {KernelVariant::Generic, {"correlation_generic", "correlation_generic_bwd_a", "correlation_generic_bwd_b"}}};
  const Shape s{1, 3, 5, 8};
  HostTensor a = random_tensor(s, 40), b = random_tensor(s, 41), dy = random_tensor(Shape{1, 9, 5, 8}, 42);
  for (KernelVariant v : kernel_variants()) {
    ScopedKernelVariant use(v);
    std::map<std::string, size_t> before;
    for (const auto& [kv, names] : kernels)
      for (const auto& k : names) before[k] = test::ctx().kernels().requests(k);
    before["correlation"] = test::ctx().kernels().requests("correlation");
    test::run_op({a, b}, corr_op(1), &dy.data);
    for (const auto& [k, n] : before) {
      const bool own = contains(kernels.at(v), k);
      if (own)
        EXPECT_GT(test::ctx().kernels().requests(k), n) << k << " under" << variant_tag(v);
      else
        EXPECT_EQ(test::ctx().kernels().requests(k), n) << k << " under" << variant_tag(v);
    }
  }
}

// The texel-buffer forward of the lanes8 variant (its default where the device takes a and b
// as texel buffers) and its storage-buffer forward (the fallback: forced with
// EPC_CORR_SSBO=1, and taken by itself when the inputs exceed maxTexelBufferElements, lowered
// here with EPC_MAX_TEXEL_ELEMENTS) run the same arithmetic in the same order: the same bits,
// on both window load paths (W % 4 == 0 and not). (The tiled and generic kernels read
// storage buffers only: their loads are coalesced on GPUs, where texel fetches gain nothing.)
TEST(Correlation, TexelAndStorageBufferPathsAgreeBitwise) {
  if (!contains(kernel_variants(), KernelVariant::Lanes8)) GTEST_SKIP() << "no lanes8 on this device";
  ScopedKernelVariant use(KernelVariant::Lanes8);
  for (const Shape& s : {Shape{2, 5, 9, 16}, Shape{2, 3, 7, 13}}) {
    HostTensor a = random_tensor(s, 12), b = random_tensor(s, 13);
    auto texel_requests = [] { return test::ctx().kernels().requests("correlation_texel"); };
    const size_t before = texel_requests();
    const auto ref = test::run_op({a, b}, corr_op(4)).output;
    ASSERT_GT(texel_requests(), before) << "the default path of " << s.str() << " is the texel kernel";
    for (const auto& [var, val] : {std::pair{"EPC_CORR_SSBO", "1"}, std::pair{"EPC_MAX_TEXEL_ELEMENTS", "16"}}) {
      setenv(var, val, 1);
      const size_t texel_before = texel_requests();
      const auto out = test::run_op({a, b}, corr_op(4)).output;
      unsetenv(var);
      EXPECT_EQ(texel_requests(), texel_before) << "with " << var << " no texel kernel is recorded";
      expect_same_bits(out, ref, "correlation " + s.str() + " with " + var);
    }
  }
}

TEST(Correlation, BadInputsThrowAndRecordNothing) {
  for (KernelVariant v : kernel_variants()) {
    ScopedKernelVariant use(v);
    Graph g(test::ctx());
    Tensor a = g.input(Shape{2, 3, 8, 8}, "a");
    Tensor b = g.input(Shape{2, 4, 8, 8}, "b");
    Tensor c = g.input(Shape{1, 3, 8, 8}, "c");
    Tensor r3 = g.input(Shape{3, 8, 8}, "r3");
    const size_t before = g.rec().command_count();
    expect_error([&] { ops::correlation(g, a, b); }, {"correlation", "[2, 3, 8, 8]", "[2, 4, 8, 8]"});
    expect_error([&] { ops::correlation(g, a, c); }, {"correlation", "[2, 3, 8, 8]", "[1, 3, 8, 8]"});
    expect_error([&] { ops::correlation(g, r3, r3); }, {"correlation", "[3, 8, 8]"});
    expect_error([&] { ops::correlation(g, a, a, -1); }, {"correlation", "-1", "[2, 3, 8, 8]"});
    expect_error([&] { ops::correlation(g, a, a, ops::kMaxCorrelationDisplacement + 1); }, {"correlation"});
    EXPECT_THROW(ops::correlation(g, Tensor(), a), Error);
    EXPECT_EQ(g.rec().command_count(), before) << variant_tag(v);
    EXPECT_FALSE(g.rec().poisoned()) << variant_tag(v);
  }
}

}  // namespace
}  // namespace epc
