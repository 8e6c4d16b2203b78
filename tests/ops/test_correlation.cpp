// Correlation (PWC-Net cost volume): forward vs the CPU reference, backward vs central finite
// differences of the double-precision reference, the zero-displacement identity, bitwise
// replay and bad inputs.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>

#include "engine/error.hpp"
#include "engine/kernel.hpp"
#include "engine/ops/correlation.hpp"
#include "tests/reference/correlation_ref.hpp"
#include "tests/support/op_harness.hpp"
#include "tests/support/test_env.hpp"

namespace epc {
namespace {

using test::HostTensor;
using test::random_tensor;

struct CorrCase {
  Shape shape;
  int d;
};

// Odd sizes, batch > 1, channels not multiples of 4, widths that are (vec4 window loads) and
// are not (scalar window loads) multiples of 4, images smaller than the displacement range,
// several tiles per row and column (a subgroup's tile is 4 x 8 pixels). d = 4 (PWC-Net) on
// both load paths, plus one smaller d; every (d, path) is a separately compiled pipeline, so
// the set is kept small.
const CorrCase kForward[] = {
    {Shape{2, 3, 7, 13}, 4},  {Shape{1, 5, 9, 16}, 4}, {Shape{3, 2, 5, 6}, 4},
    {Shape{1, 6, 3, 3}, 4},   {Shape{2, 4, 11, 20}, 4}, {Shape{1, 7, 6, 9}, 1},
};

test::DeviceOp corr_op(int d) {
  return [d](Graph& g, const std::vector<Tensor>& in) { return ops::correlation(g, in[0], in[1], d); };
}

std::vector<double> corr_ref(const std::vector<std::vector<double>>& in, const Shape& s, int d) {
  return ref::correlation<double>(in[0], in[1], s[0], s[1], s[2], s[3], d);
}

TEST(Correlation, ForwardMatchesReference) {
  for (const auto& c : kForward) {
    HostTensor a = random_tensor(c.shape, 1), b = random_tensor(c.shape, 2);
    auto r = test::run_op({a, b}, corr_op(c.d));
    const int64_t D = 2 * c.d + 1;
    EXPECT_EQ(r.shape, (Shape{c.shape[0], D * D, c.shape[2], c.shape[3]}));
    // A float32 dot product of C <= 7 products of numbers in [-1, 1], times 1/C: the rounding
    // is below 7 * 2^-24 absolute; 1e-6 leaves a margin.
    test::expect_close(r.output, corr_ref({test::to_double(a.data), test::to_double(b.data)}, c.shape, c.d), 1e-6,
                       1e-6, "correlation " + c.shape.str() + " d=" + std::to_string(c.d));
  }
}

TEST(Correlation, BackwardMatchesFiniteDifferences) {
  // The op is bilinear in (a, b), so central differences are exact up to rounding (h = 1e-5
  // on the double reference: ~1e-11). The device gradient sums 81 float products per element:
  // 1e-5 absolute / relative covers that rounding.
  const CorrCase cases[] = {{Shape{2, 3, 6, 9}, 4}, {Shape{1, 5, 5, 8}, 4}};
  for (const auto& c : cases) {
    HostTensor a = random_tensor(c.shape, 3), b = random_tensor(c.shape, 4);
    const int64_t D = 2 * c.d + 1;
    HostTensor dy = random_tensor(Shape{c.shape[0], D * D, c.shape[2], c.shape[3]}, 5);
    auto r = test::run_op({a, b}, corr_op(c.d), &dy.data);
    auto ref = [&](const std::vector<std::vector<double>>& in) { return corr_ref(in, c.shape, c.d); };
    const std::string what = "correlation " + c.shape.str() + " d=" + std::to_string(c.d);
    test::expect_close(r.grads[0], test::finite_difference(ref, {a, b}, 0, dy.data), 1e-5, 1e-5, what + " da");
    test::expect_close(r.grads[1], test::finite_difference(ref, {a, b}, 1, dy.data), 1e-5, 1e-5, what + " db");
  }
}

TEST(Correlation, SameTensorOnBothSidesAccumulates) {
  // correlation(a, a): da and db land in one gradient (written, then accumulated).
  const Shape s{1, 3, 5, 8};
  HostTensor a = random_tensor(s, 6);
  HostTensor dy = random_tensor(Shape{1, 81, 5, 8}, 7);
  auto r = test::run_op({a}, [](Graph& g, const std::vector<Tensor>& in) { return ops::correlation(g, in[0], in[0], 4); },
                        &dy.data);
  auto ref = [&](const std::vector<std::vector<double>>& in) {
    return ref::correlation<double>(in[0], in[0], 1, 3, 5, 8, 4);
  };
  test::expect_close(r.grads[0], test::finite_difference(ref, {a}, 0, dy.data), 1e-5, 1e-5, "d corr(a, a) / da");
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
  auto r = test::run_op({a}, [](Graph& g, const std::vector<Tensor>& in) { return ops::correlation(g, in[0], in[0], 4); });
  const int64_t K = 81, centre = K / 2;
  int64_t bad = 0;
  for (int64_t n = 0; n < s[0]; ++n)
    for (int64_t p = 0; p < P; ++p) {
      const float peak = r.output[size_t((n * K + centre) * P + p)];
      EXPECT_NEAR(peak, 1.0 / 6.0, 1e-6);
      for (int64_t k = 0; k < K; ++k)
        if (k != centre && !(r.output[size_t((n * K + k) * P + p)] < peak)) ++bad;
    }
  EXPECT_EQ(bad, 0) << "displacements at least as large as zero displacement";
}

TEST(Correlation, ReplaysAreBitwiseIdentical) {
  const Shape s{2, 5, 9, 13};
  HostTensor a = random_tensor(s, 9), b = random_tensor(s, 10);
  HostTensor dy = random_tensor(Shape{2, 81, 9, 13}, 11);
  test::expect_bitwise_replay({a, b}, corr_op(4), &dy.data, "correlation d=4");
}

// The texel-buffer forward (the default where the device takes a and b as texel buffers) and
// the storage-buffer forward (the fallback: forced with EPC_CORR_SSBO=1, and taken by itself
// when the inputs exceed maxTexelBufferElements, lowered here with EPC_MAX_TEXEL_ELEMENTS) run
// the same arithmetic in the same order: the same bits, on both window load paths (W % 4 == 0
// and not).
TEST(Correlation, TexelAndStorageBufferPathsAgreeBitwise) {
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
      ASSERT_EQ(out.size(), ref.size());
      EXPECT_EQ(std::memcmp(out.data(), ref.data(), ref.size() * sizeof(float)), 0)
          << "correlation " << s.str() << " with " << var;
    }
  }
}

void expect_error(const std::function<void()>& f, const std::vector<std::string>& parts) {
  try {
    f();
    ADD_FAILURE() << "accepted";
  } catch (const Error& e) {
    for (const auto& p : parts) EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
  }
}

TEST(Correlation, BadInputsThrowAndRecordNothing) {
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
  EXPECT_EQ(g.rec().command_count(), before);
  EXPECT_FALSE(g.rec().poisoned());
}

}  // namespace
}  // namespace epc
