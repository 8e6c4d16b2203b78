// concat_channels / slice_channels: exact copies forward, exact gradients backward.
#include <gtest/gtest.h>

#include "engine/ops/concat.hpp"
#include "engine/ops/elementwise.hpp"
#include "tests/support/op_harness.hpp"
#include "tests/support/test_env.hpp"

namespace epc {
namespace {

using test::HostTensor;

std::vector<double> concat_ref(const std::vector<std::vector<double>>& in, const std::vector<Shape>& shapes) {
  const int64_t N = shapes[0][0], HW = shapes[0][2] * shapes[0][3];
  std::vector<double> y;
  for (int64_t n = 0; n < N; ++n)
    for (size_t i = 0; i < in.size(); ++i) {
      const int64_t C = shapes[i][1];
      y.insert(y.end(), in[i].begin() + n * C * HW, in[i].begin() + (n + 1) * C * HW);
    }
  return y;
}

TEST(Concat, ConcatenatesAndSplitsGradients) {
  const std::vector<std::vector<Shape>> cases = {
      {Shape{2, 3, 5, 7}, Shape{2, 1, 5, 7}, Shape{2, 4, 5, 7}}, {Shape{1, 2, 3, 3}, Shape{1, 5, 3, 3}},
      {Shape{3, 1, 17, 1}, Shape{3, 1, 17, 1}}};
  for (const auto& shapes : cases) {
    std::vector<HostTensor> in;
    int64_t C = 0;
    for (size_t i = 0; i < shapes.size(); ++i) {
      in.push_back(test::random_tensor(shapes[i], 90 + uint32_t(i)));
      C += shapes[i][1];
    }
    Shape out{shapes[0][0], C, shapes[0][2], shapes[0][3]};
    HostTensor dy = test::random_tensor(out, 99);
    auto r = test::run_op(in, [](Graph& g, const std::vector<Tensor>& t) { return ops::concat_channels(g, t); }, &dy.data);
    EXPECT_EQ(r.shape, out);
    std::vector<std::vector<double>> ind;
    for (auto& t : in) ind.push_back(test::to_double(t.data));
    test::expect_close(r.output, concat_ref(ind, shapes), 0, 0, "concat " + out.str());
    auto ref_fn = [&](const std::vector<std::vector<double>>& x) { return concat_ref(x, shapes); };
    for (size_t i = 0; i < in.size(); ++i)
      test::expect_close(r.grads[i], test::finite_difference(ref_fn, in, i, dy.data), 1e-9, 1e-6,
                         "concat grad " + std::to_string(i));
  }
}

TEST(Concat, SliceAndItsGradient) {
  const Shape s{2, 6, 4, 5};
  HostTensor x = test::random_tensor(s, 100);
  HostTensor dy = test::random_tensor(Shape{2, 3, 4, 5}, 101);
  auto r = test::run_op({x}, [](Graph& g, const std::vector<Tensor>& t) { return ops::slice_channels(g, t[0], 2, 3); },
                        &dy.data);
  auto ref_fn = [&](const std::vector<std::vector<double>>& in) {
    std::vector<double> y;
    for (int64_t n = 0; n < 2; ++n)
      for (int64_t c = 2; c < 5; ++c)
        for (int64_t i = 0; i < 20; ++i) y.push_back(in[0][size_t((n * 6 + c) * 20 + i)]);
    return y;
  };
  test::expect_close(r.output, ref_fn({test::to_double(x.data)}), 0, 0, "slice");
  test::expect_close(r.grads[0], test::finite_difference(ref_fn, {x}, 0, dy.data), 1e-9, 1e-6, "slice grad");
}

TEST(Concat, SameTensorTwiceAccumulates) {
  HostTensor x = test::random_tensor(Shape{1, 2, 3, 4}, 102);
  HostTensor dy = test::random_tensor(Shape{1, 4, 3, 4}, 103);
  auto r = test::run_op({x}, [](Graph& g, const std::vector<Tensor>& t) { return ops::concat_channels(g, {t[0], t[0]}); },
                        &dy.data);
  std::vector<double> expect(24);
  for (size_t i = 0; i < 24; ++i) expect[i] = double(dy.data[i]) + double(dy.data[i + 24]);
  test::expect_close(r.grads[0], expect, 1e-7, 1e-7, "x twice");
}

TEST(Concat, SliceBatchIsAViewWithARegionGradient) {
  const Shape s{4, 2, 3, 2};  // 12 floats per element: every start is 16-byte aligned
  HostTensor x = test::random_tensor(s, 104);
  HostTensor dy = test::random_tensor(Shape{2, 2, 3, 2}, 105);
  auto r = test::run_op({x}, [](Graph& g, const std::vector<Tensor>& t) { return ops::slice_batch(g, t[0], 1, 2); },
                        &dy.data);
  auto ref_fn = [&](const std::vector<std::vector<double>>& in) {
    return std::vector<double>(in[0].begin() + 12, in[0].begin() + 36);
  };
  test::expect_close(r.output, ref_fn({test::to_double(x.data)}), 0, 0, "slice_batch");
  test::expect_close(r.grads[0], test::finite_difference(ref_fn, {x}, 0, dy.data), 1e-9, 1e-6, "slice_batch grad");
  // Both halves used: the gradients of the two slices land in their own regions, none lost.
  HostTensor dy2 = test::random_tensor(Shape{2, 2, 3, 2}, 106);
  auto both = test::run_op(
      {x},
      [](Graph& g, const std::vector<Tensor>& t) {
        return ops::add(g, ops::slice_batch(g, t[0], 0, 2), ops::scale(g, ops::slice_batch(g, t[0], 2, 2), 3.0f));
      },
      &dy2.data);
  std::vector<double> expect(48);
  for (size_t i = 0; i < 24; ++i) {
    expect[i] = dy2.data[i];
    expect[24 + i] = 3.0 * double(dy2.data[i]);
  }
  test::expect_close(both.grads[0], expect, 1e-6, 1e-6, "two slices");
}

TEST(Concat, BadInputs) {
  Graph g(test::ctx());
  Tensor a = g.input(Shape{2, 3, 4, 4}, "a"), b = g.input(Shape{2, 3, 4, 5}, "b");
  Tensor odd = g.input(Shape{2, 1, 1, 3}, "odd");
  const size_t before = g.rec().command_count();  // inputs record a staging copy on GPUs
  EXPECT_THROW(ops::concat_channels(g, {a, b}), Error);
  EXPECT_THROW(ops::concat_channels(g, {}), Error);
  EXPECT_THROW(ops::slice_channels(g, a, 2, 2), Error);
  EXPECT_THROW(ops::slice_channels(g, a, -1, 1), Error);
  EXPECT_THROW(ops::slice_batch(g, a, 1, 2), Error);
  EXPECT_THROW(ops::slice_batch(g, odd, 1, 1), Error);  // 3 floats per element: misaligned
  EXPECT_EQ(g.rec().command_count(), before);
}

}  // namespace
}  // namespace epc
