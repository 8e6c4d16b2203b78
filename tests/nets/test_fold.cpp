// Batch norm folded into the convolutions (nets/fold.hpp): DepthNet and MotionNet built with
// batch_norm = false and filled by fold_batch_norm compute, at inference (running statistics),
// what the trained networks compute, up to float rounding; with batch norm statistics far
// from the identity, so that a missing or misplaced scale or shift cannot pass.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "engine/graph.hpp"
#include "nets/depth_net.hpp"
#include "nets/fold.hpp"
#include "nets/init.hpp"
#include "nets/motion_net.hpp"
#include "tests/support/op_harness.hpp"
#include "tests/support/test_env.hpp"

namespace epc {
namespace {

constexpr int64_t kH = 64, kW = 128;

// He weights, then every batch norm's gamma, beta, running mean and variance drawn away from
// (1, 0, 0, 1): the folds scale by 0.5-2 and shift by up to +-1.
void randomise(ParameterSet& ps, uint64_t seed) {
  nets::init_parameters(ps, seed);
  std::mt19937 rng(uint32_t(seed + 1));
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (const std::vector<Tensor>* list : {&ps.params(), &ps.states()})
    for (const Tensor& t : *list) {
      const std::string& n = t.name();
      auto ends = [&](const char* s) { return n.size() > std::strlen(s) && n.compare(n.size() - std::strlen(s), std::strlen(s), s) == 0; };
      std::vector<float> v(size_t(t.numel()));
      if (ends(".bn.weight")) for (float& x : v) x = 0.5f + u(rng);
      else if (ends(".bn.bias")) for (float& x : v) x = u(rng) - 0.5f;
      else if (ends(".bn.running_mean")) for (float& x : v) x = 0.2f * (u(rng) - 0.5f);
      else if (ends(".bn.running_var")) for (float& x : v) x = 0.25f + 2.0f * u(rng);
      else continue;
      ps.upload(n, v);
    }
}

std::vector<float> image(uint32_t seed, int64_t n) {
  return test::random_tensor(Shape{n, 3, kH, kW}, seed).data;
}

void expect_near_all(const std::vector<float>& got, const std::vector<float>& want, double rel, const std::string& what) {
  ASSERT_EQ(got.size(), want.size()) << what;
  double scale = 0;
  for (float w : want) scale = std::max(scale, double(std::fabs(w)));
  size_t bad = 0;
  for (size_t i = 0; i < got.size(); ++i) bad += std::fabs(double(got[i]) - double(want[i])) > rel * scale + 1e-7;
  EXPECT_EQ(bad, 0u) << what << ": " << bad << " of " << got.size() << " values differ by more than " << rel
                     << " of the largest (" << scale << ")";
}

// A network with batch norm (random weights and statistics) and its folded twin.
template <class Net, class Config>
struct FoldedPair {
  ParameterSet trained, folded;
  Net net, fnet;
  FoldedPair(const Config& cfg, uint64_t seed)
      : trained(test::ctx()), folded(test::ctx()), net(trained, cfg), fnet(folded, without_batch_norm(cfg)) {
    trained.materialize();
    folded.materialize();
    randomise(trained, seed);
    nets::fold_batch_norm(test::ctx(), trained, folded);
  }
  static Config without_batch_norm(Config c) {
    c.batch_norm = false;
    return c;
  }
};

TEST(FoldBatchNorm, DepthNetComputesTheSameDepth) {
  nets::DepthNetConfig cfg;
  cfg.width = 0.25;
  cfg.height = kH;
  cfg.width_px = kW;
  cfg.edges = false;
  const FoldedPair<nets::DepthNet, nets::DepthNetConfig> p(cfg, 3);
  EXPECT_LT(p.folded.count(), p.trained.count()) << "gamma and beta become one bias per layer";

  Graph g(test::ctx());
  const Tensor x = g.input({2, 3, kH, kW}, "x");
  const nets::DepthOutput a = p.net.forward(g, x, nets::Mode::Infer), b = p.fnet.forward(g, x, nets::Mode::Infer);
  for (const auto& t : {a.depth, b.depth})
    for (const Tensor& d : t) g.fetch(d);
  g.set_input(x, image(7, 2));
  g.run();
  for (size_t s = 0; s < a.depth.size(); ++s) {
    const std::vector<float> want = g.read(a.depth[s]), got = g.read(b.depth[s]);
    expect_near_all(got, want, 1e-4, "depth scale " + std::to_string(s));
    EXPECT_NE(got, want) << "the folded network is a different computation, not a copy";
  }
}

TEST(FoldBatchNorm, MotionNetComputesTheSamePoseAndMask) {
  nets::MotionNetConfig cfg;
  cfg.width = 0.25;
  cfg.height = kH;
  cfg.width_px = kW;
  const FoldedPair<nets::MotionNet, nets::MotionNetConfig> p(cfg, 4);

  Graph g(test::ctx());
  const Tensor t = g.input({2, 3, kH, kW}, "t"), s0 = g.input({2, 3, kH, kW}, "s0"), s1 = g.input({2, 3, kH, kW}, "s1");
  const nets::MotionOutput a = p.net.forward(g, t, {s0, s1}, nets::Mode::Infer), b = p.fnet.forward(g, t, {s0, s1}, nets::Mode::Infer);
  for (const nets::MotionOutput* m : {&a, &b}) {
    for (const Tensor& q : m->pose) g.fetch(q);
    for (const Tensor& k : m->mask) g.fetch(k);
  }
  g.set_input(t, image(8, 2));
  g.set_input(s0, image(9, 2));
  g.set_input(s1, image(10, 2));
  g.run();
  for (size_t i = 0; i < a.pose.size(); ++i) expect_near_all(g.read(b.pose[i]), g.read(a.pose[i]), 1e-4, "pose " + std::to_string(i));
  for (size_t i = 0; i < a.mask.size(); ++i) expect_near_all(g.read(b.mask[i]), g.read(a.mask[i]), 1e-4, "mask " + std::to_string(i));
}

TEST(FoldBatchNorm, ANetworkOfAnotherShapeIsRefusedByName) {
  Context& c = test::ctx();
  nets::MotionNetConfig cfg;
  cfg.width = 0.25;
  cfg.height = kH;
  cfg.width_px = kW;
  ParameterSet trained(c), other(c), plain(c);
  nets::MotionNet net(trained, cfg);
  nets::MotionNetConfig wider = cfg;
  wider.width = 0.5;
  wider.batch_norm = false;
  nets::MotionNet wide(other, wider);
  trained.materialize();
  other.materialize();
  test::expect_error([&] { nets::fold_batch_norm(c, trained, other); }, {"fold_batch_norm", "motion.enc1.conv.weight"});
  nets::MotionNetConfig no_mask = cfg;  // a folded set that names a tensor the trained one lacks
  no_mask.batch_norm = false;
  nets::MotionNet fnet(plain, no_mask, "pose_only");
  plain.materialize();
  test::expect_error([&] { nets::fold_batch_norm(c, trained, plain); }, {"fold_batch_norm", "has no tensor", "pose_only."});
}

}  // namespace
}  // namespace epc
