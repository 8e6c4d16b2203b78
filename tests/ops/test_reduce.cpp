// sum / mean: forward vs a double reference, backward vs finite differences, replay bits.
#include <gtest/gtest.h>

#include <cmath>

#include "engine/kernel.hpp"
#include "engine/ops/reduce.hpp"
#include "tests/support/kernel_variants.hpp"
#include "tests/support/op_harness.hpp"
#include "tests/support/test_env.hpp"

namespace epc {
namespace {

using test::HostTensor;

const Shape kShapes[] = {Shape{1}, Shape{7}, Shape{2049}, Shape{3, 5, 7, 11}, Shape{4, 3, 128, 104}};

TEST(Reduce, SumAndMeanMatchReference) {
  for (bool average : {false, true})
    for (const auto& s : kShapes) {
      HostTensor x = test::random_tensor(s, 51);
      auto r = test::run_op({x}, [&](Graph& g, const std::vector<Tensor>& in) {
        return average ? ops::mean(g, in[0]) : ops::sum(g, in[0]);
      });
      double sum = 0, abs_sum = 0;
      for (float v : x.data) { sum += v; abs_sum += std::abs(v); }
      const double n = double(x.data.size());
      const double expect = average ? sum / n : sum;
      // Float32 summation in chunks: error bound ~ eps * sqrt(chunk) * sum|x|; 1e-6 * sum|x| is safe.
      const double tol = 1e-6 * (average ? abs_sum / n : abs_sum) + 1e-7;
      ASSERT_EQ(r.output.size(), 1u);
      EXPECT_NEAR(r.output[0], expect, tol) << (average ? "mean " : "sum ") << s.str();
      EXPECT_EQ(r.shape, Shape{1});
    }
}

TEST(Reduce, BackwardMatchesFiniteDifferences) {
  for (bool average : {false, true})
    for (const Shape& s : {Shape{7}, Shape{2, 3, 4, 5}}) {
      HostTensor x = test::random_tensor(s, 52);
      std::vector<float> dy = {0.75f};
      auto r = test::run_op({x}, [&](Graph& g, const std::vector<Tensor>& in) {
        return average ? ops::mean(g, in[0]) : ops::sum(g, in[0]);
      }, &dy);
      auto fd = test::finite_difference(
          [&](const std::vector<std::vector<double>>& in) {
            double t = 0;
            for (double v : in[0]) t += v;
            return std::vector<double>{average ? t / double(in[0].size()) : t};
          },
          {x}, 0, dy);
      test::expect_close(r.grads[0], fd, 1e-7, 1e-6, std::string(average ? "mean" : "sum") + " grad " + s.str());
    }
}

TEST(Reduce, MeanSpatialAndItsGradient) {
  for (const Shape& s : {Shape{2, 3, 4, 5}, Shape{1, 12, 2, 7}, Shape{3, 1, 1, 1}}) {
    HostTensor x = test::random_tensor(s, 54);
    HostTensor dy = test::random_tensor(Shape{s[0], s[1], 1, 1}, 55);
    auto r = test::run_op({x}, [](Graph& g, const std::vector<Tensor>& in) { return ops::mean_spatial(g, in[0]); }, &dy.data);
    auto ref_fn = [&](const std::vector<std::vector<double>>& in) {
      std::vector<double> y;
      const int64_t hw = s[2] * s[3];
      for (int64_t j = 0; j < s[0] * s[1]; ++j) {
        double t = 0;
        for (int64_t i = 0; i < hw; ++i) t += in[0][size_t(j * hw + i)];
        y.push_back(t / double(hw));
      }
      return y;
    };
    EXPECT_EQ(r.shape, (Shape{s[0], s[1], 1, 1}));
    test::expect_close(r.output, ref_fn({test::to_double(x.data)}), 1e-6, 1e-6, "mean_spatial " + s.str());
    test::expect_close(r.grads[0], test::finite_difference(ref_fn, {x}, 0, dy.data), 1e-7, 1e-6, "grad " + s.str());
  }
  Graph g(test::ctx());
  EXPECT_THROW(ops::mean_spatial(g, g.alloc(Shape{3, 4}, "flat")), Error);
}

// Planes past lavapipe's loop limit (65,535 iterations per invocation) sum in chunks: the mean
// of a full-resolution 832x256 map (the translation search's photometric error) once read
// 65,535 of its 212,992 values.
TEST(Reduce, MeanSpatialOfPlanesPastTheLoopLimit) {
  const Shape s{2, 1, 256, 832};
  HostTensor x = test::random_tensor(s, 56, 0.0f, 1.0f);
  auto r = test::run_op({x}, [](Graph& g, const std::vector<Tensor>& in) { return ops::mean_spatial(g, in[0]); });
  const int64_t hw = s[2] * s[3];
  for (int64_t j = 0; j < 2; ++j) {
    double t = 0;
    for (int64_t i = 0; i < hw; ++i) t += x.data[size_t(j * hw + i)];
    EXPECT_NEAR(r.output[size_t(j)], t / double(hw), 1e-6) << "plane " << j;
  }
}

// sum and mean through texel buffers (lavapipe's default) and storage buffers: the same bits
// (the harness's own loss sums too, so which kernel the op took is checked on a graph of its
// own, at the end).
TEST(Reduce, TexelAndStorageBufferPathsAgreeBitwise) {
  if (!test::supports_variant(KernelVariant::Lanes8)) GTEST_SKIP() << "no lanes8 on this device";
  for (const Shape& s : {Shape{3, 5, 64}, Shape{7, 13}}) {
    test::HostTensor x = test::random_tensor(s, 8);
    const std::vector<float> dy{0.75f};
    test::expect_texel_inputs_agree({x}, [](Graph& g, const std::vector<Tensor>& in) { return ops::sum(g, in[0]); },
                                    &dy, "sum_partial_texel", std::nullopt, "sum " + s.str());
    test::expect_texel_inputs_agree({x}, [](Graph& g, const std::vector<Tensor>& in) { return ops::mean(g, in[0]); },
                                    &dy, "sum_partial_texel", std::nullopt, "mean " + s.str());
  }
  test::ScopedKernelVariant lanes8(KernelVariant::Lanes8);
  for (const Shape& s : {Shape{3, 5, 64}, Shape{7, 13}}) {
    Graph g(test::ctx());
    const size_t before = test::ctx().kernels().requests("sum_partial_texel");
    ops::sum(g, g.input(s, "x"));
    EXPECT_EQ(test::ctx().kernels().requests("sum_partial_texel") > before, s.numel() % 4 == 0) << s.str();
  }
}

TEST(Reduce, ReplaysAreBitwiseIdentical) {
  HostTensor x = test::random_tensor(Shape{4, 3, 64, 100}, 53);
  std::vector<float> dy = {1.5f};
  test::expect_bitwise_replay({x}, [](Graph& g, const std::vector<Tensor>& in) { return ops::mean(g, in[0]); }, &dy,
                              "mean");
}

}  // namespace
}  // namespace epc
