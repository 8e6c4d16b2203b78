#include "tests/support/op_harness.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include <gtest/gtest.h>

#include "engine/error.hpp"
#include "engine/kernel.hpp"
#include "engine/ops/elementwise.hpp"
#include "engine/ops/reduce.hpp"
#include "tests/support/kernel_variants.hpp"
#include "tests/support/test_env.hpp"

namespace epc::test {

HostTensor random_tensor(const Shape& shape, uint32_t seed, float lo, float hi) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> dist(lo, hi);
  HostTensor t{shape, std::vector<float>(size_t(shape.numel()))};
  for (float& v : t.data) v = dist(rng);
  return t;
}

std::vector<double> to_double(const std::vector<float>& v) { return {v.begin(), v.end()}; }

OpGraph::OpGraph(const std::vector<HostTensor>& inputs, const DeviceOp& op, const std::vector<float>* dy,
                 std::vector<bool> wants_grad)
    : g_(ctx()) {
  if (wants_grad.empty()) wants_grad.assign(inputs.size(), true);
  for (size_t i = 0; i < inputs.size(); ++i) {
    in_.push_back(g_.input(inputs[i].shape, "in" + std::to_string(i)));
    in_.back().set_requires_grad(dy && wants_grad[i]);
  }
  y_ = op(g_, in_);
  g_.fetch(y_);
  grads_.resize(inputs.size());
  if (dy) {
    Tensor upstream = g_.input(y_.shape(), "dy");
    Tensor loss = ops::sum(g_, ops::mul(g_, y_, upstream));
    g_.backward(loss);
    for (size_t i = 0; i < inputs.size(); ++i)
      if (wants_grad[i]) {
        grads_[i] = g_.grad(in_[i]);
        if (grads_[i].defined()) g_.fetch(grads_[i]);
      }
    g_.set_input(upstream, *dy);
  }
  for (size_t i = 0; i < inputs.size(); ++i) g_.set_input(in_[i], inputs[i].data);
}

OpResult OpGraph::run() {
  g_.run();
  OpResult r{y_.shape(), g_.read(y_), {}};
  r.grads.resize(in_.size());
  for (size_t i = 0; i < in_.size(); ++i)
    if (grads_[i].defined()) r.grads[i] = g_.read(grads_[i]);
  return r;
}

void expect_directional_gradients(const std::vector<HostTensor>& inputs, const DeviceOp& op,
                                  const std::vector<bool>& check, const std::vector<double>& h, double rtol,
                                  double atol, const std::string& what) {
  const std::vector<float> dy{1.0f};
  const OpResult r = run_op(inputs, op, &dy, check);
  ASSERT_EQ(r.output.size(), 1u) << what << ": the op must return one value";
  for (size_t i = 0; i < inputs.size(); ++i) {
    if (!check[i]) continue;
    ASSERT_EQ(r.grads[i].size(), inputs[i].data.size()) << what << ": no gradient for input " << i;
    // Along the gradient itself (scaled to entries of at most 1: its derivative stands out of
    // the float noise) and along a random direction.
    double largest = 0;
    for (float v : r.grads[i]) largest = std::max(largest, double(std::abs(v)));
    EXPECT_GT(largest, 0.0) << what << ", input " << i << ": an all-zero gradient (nothing to check along it)";
    HostTensor along_gradient{inputs[i].shape, r.grads[i]};
    for (float& v : along_gradient.data) v = largest > 0 ? float(double(v) / largest) : 0.0f;
    const HostTensor directions[2] = {along_gradient, random_tensor(inputs[i].shape, uint32_t(1000 + i))};
    for (const HostTensor& v : directions) {
      double analytic = 0;
      for (size_t k = 0; k < v.data.size(); ++k) analytic += double(r.grads[i][k]) * double(v.data[k]);
      auto value_at = [&](double step) {
        std::vector<HostTensor> moved = inputs;
        for (size_t k = 0; k < v.data.size(); ++k) moved[i].data[k] += float(step * double(v.data[k]));
        return double(run_op(moved, op).output.at(0));
      };
      const double numeric = (value_at(h[i]) - value_at(-h[i])) / (2.0 * h[i]);
      // Float rounding of the value and of the sums inside: some units in its last place, over 2h.
      const double noise = 32.0 * std::abs(double(r.output[0])) * 0x1p-23 / (2.0 * h[i]);
      EXPECT_LE(std::abs(analytic - numeric), atol + noise + rtol * std::abs(numeric))
          << what << ", input " << i << (&v == &directions[0] ? ", along the gradient: " : ", along a random direction: ")
          << analytic << ", central difference " << numeric;
    }
  }
}

void expect_bitwise_replay(const std::vector<HostTensor>& inputs, const DeviceOp& op, const std::vector<float>* dy,
                           const std::string& what) {
  OpGraph og(inputs, op, dy);
  OpResult a = og.run(), b = og.run();
  ASSERT_EQ(a.output.size(), b.output.size());
  EXPECT_EQ(std::memcmp(a.output.data(), b.output.data(), a.output.size() * sizeof(float)), 0) << what << " output";
  for (size_t i = 0; i < a.grads.size(); ++i) {
    ASSERT_EQ(a.grads[i].size(), b.grads[i].size());
    EXPECT_EQ(std::memcmp(a.grads[i].data(), b.grads[i].data(), a.grads[i].size() * sizeof(float)), 0)
        << what << " gradient of input " << i;
  }
}

void expect_texel_inputs_agree(const std::vector<HostTensor>& inputs, const DeviceOp& op, const std::vector<float>* dy,
                               const std::string& texel_kernel, std::optional<bool> expect_texel,
                               const std::string& what) {
  ScopedKernelVariant lanes8(KernelVariant::Lanes8);
  auto requests = [&] { return ctx().kernels().requests(texel_kernel); };
  size_t before = requests();
  const OpResult texel = run_op(inputs, op, dy);
  if (expect_texel) {
    EXPECT_EQ(requests() > before, *expect_texel) << what << ": " << texel_kernel << " recorded by default";
  }
  setenv("EPC_TENSOR_IO_SSBO", "1", 1);
  before = requests();
  const OpResult ssbo = run_op(inputs, op, dy);
  unsetenv("EPC_TENSOR_IO_SSBO");
  EXPECT_EQ(requests(), before) << what << ": no texel kernel with EPC_TENSOR_IO_SSBO=1";
  ASSERT_EQ(texel.output.size(), ssbo.output.size());
  EXPECT_EQ(std::memcmp(texel.output.data(), ssbo.output.data(), texel.output.size() * sizeof(float)), 0)
      << what << " output";
  ASSERT_EQ(texel.grads.size(), ssbo.grads.size());
  for (size_t i = 0; i < texel.grads.size(); ++i) {
    ASSERT_EQ(texel.grads[i].size(), ssbo.grads[i].size());
    EXPECT_EQ(std::memcmp(texel.grads[i].data(), ssbo.grads[i].data(), texel.grads[i].size() * sizeof(float)), 0)
        << what << " gradient of input " << i;
  }
}

std::vector<double> finite_difference(const ReferenceOp& ref, const std::vector<HostTensor>& inputs, size_t which,
                                      const std::vector<float>& dy, double h) {
  std::vector<std::vector<double>> x;
  for (const auto& t : inputs) x.push_back(to_double(t.data));
  auto loss = [&] {
    auto y = ref(x);
    double s = 0;
    for (size_t i = 0; i < y.size(); ++i) s += double(dy[i]) * y[i];
    return s;
  };
  std::vector<double> g(x[which].size());
  for (size_t i = 0; i < g.size(); ++i) {
    const double orig = x[which][i];
    x[which][i] = orig + h;
    const double up = loss();
    x[which][i] = orig - h;
    const double down = loss();
    x[which][i] = orig;
    g[i] = (up - down) / (2 * h);
  }
  return g;
}

void expect_close(const std::vector<float>& actual, const std::vector<double>& expected, double atol, double rtol,
                  const std::string& what) {
  ASSERT_EQ(actual.size(), expected.size()) << what;
  size_t worst = 0, bad = 0;
  double worst_excess = -1;
  for (size_t i = 0; i < actual.size(); ++i) {
    const double err = std::abs(double(actual[i]) - expected[i]);
    const double tol = atol + rtol * std::abs(expected[i]);
    if (!(err <= tol)) ++bad;
    if (!(err - tol <= worst_excess)) { worst_excess = err - tol; worst = i; }
  }
  EXPECT_EQ(bad, 0u) << what << ": " << bad << " of " << actual.size() << " elements off; worst at " << worst
                     << ": got " << actual[worst] << ", expected " << expected[worst];
}

void expect_error(const std::function<void()>& f, const std::vector<std::string>& parts) {
  try {
    f();
    ADD_FAILURE() << "accepted";
  } catch (const Error& e) {
    for (const auto& p : parts) EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
  }
}

}  // namespace epc::test
