// The autograd tape and whole-step replay.
#include <gtest/gtest.h>

#include <cstring>

#include "engine/context.hpp"
#include "engine/error.hpp"
#include "engine/optim.hpp"
#include "tests/support/op_harness.hpp"
#include "tests/support/small_net.hpp"
#include "tests/support/test_env.hpp"

namespace epc {
namespace {

const Shape kInput{2, 3, 9, 11};
const Shape kOutput{2, 2, 9, 11};

// One training step: forward, loss, backward, Adam.
struct Step {
  Graph g;
  Tensor x, target, loss;
  Step(Context& c, ParameterSet& ps, const test::SmallNet& net, Adam& adam) : g(c) {
    g.use_parameters(ps);
    x = g.input(kInput, "x");
    target = g.input(kOutput, "target");
    loss = net.mse(g, x, target);
    g.fetch(loss);
    g.backward(loss);
    adam.record_step(g);
  }
  float run(const std::vector<float>& xv, const std::vector<float>& tv) {
    g.set_input(x, xv);
    g.set_input(target, tv);
    g.run();
    return g.read(loss)[0];
  }
};

TEST(Graph, ReplayedStepEqualsReRecordedSteps) {
  Context& c = test::ctx();
  ParameterSet ps_replay(c), ps_rerecord(c);
  test::SmallNet net_a(ps_replay, {3, 4, 2}), net_b(ps_rerecord, {3, 4, 2});
  ps_replay.materialize();
  ps_rerecord.materialize();
  net_a.init(ps_replay, 7);
  net_b.init(ps_rerecord, 7);
  Adam adam_a(ps_replay, {1e-2f}), adam_b(ps_rerecord, {1e-2f});
  Step replayed(c, ps_replay, net_a, adam_a);
  for (uint32_t k = 0; k < 100; ++k) {
    auto x = test::random_tensor(kInput, 1000 + k), t = test::random_tensor(kOutput, 2000 + k);
    const float la = replayed.run(x.data, t.data);
    Step fresh(c, ps_rerecord, net_b, adam_b);
    const float lb = fresh.run(x.data, t.data);
    ASSERT_EQ(std::memcmp(&la, &lb, 4), 0) << "step " << k << ": " << la << " vs " << lb;
  }
  for (size_t i = 0; i < ps_replay.params().size(); ++i) {
    auto a = ps_replay.params()[i].download(c), b = ps_rerecord.params()[i].download(c);
    EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * 4), 0) << ps_replay.params()[i].name();
  }
  EXPECT_EQ(adam_a.step(), 100u);
}

TEST(Graph, GradientsOfAWholeNetMatchFiniteDifferences) {
  // Loss gradient w.r.t. the input through conv, relu, conv, sub, square, mean.
  Context& c = test::ctx();
  ParameterSet ps(c);
  test::SmallNet net(ps, {2, 3, 1});
  ps.materialize();
  net.init(ps, 3);
  const Shape in{1, 2, 5, 4}, out{1, 1, 5, 4};
  auto x = test::random_tensor(in, 5), t = test::random_tensor(out, 6);
  Graph g(c);
  g.use_parameters(ps);
  Tensor xi = g.input(in, "x");
  xi.set_requires_grad(true);
  Tensor ti = g.input(out, "t");
  Tensor loss = net.mse(g, xi, ti);
  g.backward(loss);
  Tensor gx = g.grad(xi);
  g.fetch(gx);
  g.fetch(loss);
  g.set_input(ti, t.data);
  auto loss_at = [&](const std::vector<float>& xv) {
    g.set_input(xi, xv);
    g.run();
    return double(g.read(loss)[0]);
  };
  loss_at(x.data);
  auto analytic = g.read(gx);
  // Central differences of the float32 device loss itself: h = 1e-2 keeps rounding of the
  // loss (~1e-7 relative) well below the O(h^2) truncation error; relu kinks are avoided by
  // the random weights with high probability and checked by a loose 2 % tolerance.
  for (size_t i = 0; i < x.data.size(); i += 3) {
    auto xp = x.data, xm = x.data;
    xp[i] += 1e-2f;
    xm[i] -= 1e-2f;
    const double fd = (loss_at(xp) - loss_at(xm)) / 2e-2;
    EXPECT_NEAR(analytic[i], fd, 2e-2 * std::abs(fd) + 1e-4) << "input element " << i;
  }
}

TEST(Graph, BackwardRejectsBadLosses) {
  Graph g(test::ctx());
  Tensor x = g.input(Shape{4}, "x");
  x.set_requires_grad(true);
  Tensor y = ops::exp(g, x);
  EXPECT_THROW(g.backward(y), Error);  // not a scalar
  Tensor constant = ops::sum(g, g.input(Shape{3}, "c"));
  EXPECT_THROW(g.backward(constant), Error);  // depends on nothing trainable
  Tensor s = ops::sum(g, y);
  g.backward(s);
  EXPECT_THROW(g.backward(s), Error);  // twice
}

TEST(Graph, AFailureInsideAnOpPoisonsTheGraph) {
  Graph g(test::ctx());
  Tensor x = g.input(Shape{4}, "x");
  x.set_requires_grad(true);
  Tensor y = ops::exp(g, x);
  // An op whose backward records a dispatch and then fails: its half-recorded work must
  // never be replayed.
  g.record_backward("failing_op", {y}, [](Graph& gg) {
    ops::fill(gg, gg.alloc(Shape{4}, "scratch"), 0.0f);
    throw Error("failing_op: simulated failure");
  });
  Tensor loss = ops::sum(g, y);
  EXPECT_THROW(g.backward(loss), Error);
  EXPECT_TRUE(g.rec().poisoned());
  try {
    g.run();
    FAIL() << "a poisoned graph ran";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("simulated failure"), std::string::npos) << e.what();
  }
}

TEST(Graph, InputsAreChecked) {
  Graph g(test::ctx());
  Tensor x = g.input(Shape{2, 3}, "x");
  Tensor other = g.alloc(Shape{2, 3}, "not_an_input");
  EXPECT_THROW(g.set_input(x, std::vector<float>(5)), Error);
  EXPECT_THROW(g.set_input(other, std::vector<float>(6)), Error);
}

}  // namespace
}  // namespace epc
