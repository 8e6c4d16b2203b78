// The three networks: output shapes, parameter counts against closed forms, gradients
// through the whole net, overfitting, checkpoints and seeded initialisation.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <random>

#include "engine/checkpoint.hpp"
#include "engine/ops/elementwise.hpp"
#include "engine/ops/reduce.hpp"
#include "engine/optim.hpp"
#include "nets/depth_net.hpp"
#include "nets/flow_net.hpp"
#include "nets/init.hpp"
#include "nets/motion_net.hpp"
#include "tests/support/op_harness.hpp"
#include "tests/support/test_env.hpp"

namespace epc {
namespace {

using nets::scaled;

// ---- closed-form parameter counts, written independently of the network code ----

int64_t conv_bn(int64_t k, int64_t cin, int64_t c) { return k * k * cin * c + 2 * c; }   // no bias, BN gamma+beta
int64_t conv_bias(int64_t k, int64_t cin, int64_t c) { return k * k * cin * c + c; }
int64_t upconv_bn(int64_t cin, int64_t c) { return 16 * cin * c + 2 * c; }
int64_t upconv_bias(int64_t cin, int64_t c) { return 16 * cin * c + c; }

int64_t depth_net_count(double w, bool edges) {
  const int64_t enc[7] = {32, 64, 128, 256, 512, 512, 512}, dec[7] = {512, 512, 256, 128, 64, 32, 16};
  const int64_t k[7] = {7, 5, 3, 3, 3, 3, 3};
  int64_t n = 0, cin = 3, e[7], d[7];
  for (int i = 0; i < 7; ++i) {
    e[i] = scaled(enc[i], w);
    d[i] = scaled(dec[i], w);
    n += conv_bn(k[i], cin, e[i]) + conv_bn(k[i], e[i], e[i]);
    cin = e[i];
  }
  auto decoder = [&](int64_t outputs) {
    int64_t m = 0, in = e[6];
    for (int i = 0; i < 7; ++i) {
      const int level = 7 - i;
      m += upconv_bn(in, d[i]);
      m += conv_bn(3, d[i] + (level >= 2 ? e[level - 2] : 0) + (level <= 3 ? outputs : 0), d[i]);
      if (level <= 4) m += conv_bias(3, d[i], outputs);
      in = d[i];
    }
    return m;
  };
  return n + decoder(2) + (edges ? decoder(1) : 0);
}

int64_t motion_net_count(double w, int sources) {
  const int64_t enc[7] = {16, 32, 64, 128, 256, 256, 256}, k[7] = {7, 5, 3, 3, 3, 3, 3};
  int64_t n = 0, cin = 3 * (1 + sources), e[7];
  for (int i = 0; i < 7; ++i) {
    e[i] = scaled(enc[i], w);
    n += conv_bn(k[i], cin, e[i]);
    cin = e[i];
  }
  n += conv_bias(1, e[6], 6 * sources);
  int64_t in = e[6];
  for (int level = 7; level >= 1; --level) {
    const int64_t c = level >= 2 ? e[level - 2] : scaled(16, w);
    n += upconv_bn(in, c) + conv_bn(3, c + (level >= 2 ? e[level - 2] : 0) + (level <= 3 ? sources : 0), c);
    if (level <= 4) n += conv_bias(3, c, sources);
    in = c;
  }
  return n;
}

int64_t flow_net_count(double w) {
  const int64_t pyr[6] = {16, 32, 64, 96, 128, 196}, dense[5] = {128, 128, 96, 64, 32};
  const int64_t ctx[6] = {128, 128, 128, 96, 64, 32};
  int64_t n = 0, cin = 3, p[6];
  for (int l = 0; l < 6; ++l) {
    p[l] = scaled(pyr[l], w);
    n += conv_bias(3, cin, p[l]) + conv_bias(3, p[l], p[l]);
    cin = p[l];
  }
  for (int level = 6; level >= 2; --level) {
    int64_t in = level == 6 ? 81 : 81 + p[level - 1] + 4;
    for (int64_t c : dense) {
      n += conv_bias(3, in, scaled(c, w));
      in += scaled(c, w);
    }
    n += conv_bias(3, in, 2);
    if (level > 2) {
      n += upconv_bias(2, 2) + upconv_bias(in, 2);
    } else {
      int64_t ci = in;
      for (int64_t c : ctx) {
        n += conv_bias(3, ci, scaled(c, w));
        ci = scaled(c, w);
      }
      n += conv_bias(3, ci, 2);
    }
  }
  return n;
}

TEST(Nets, ParameterCountsMatchClosedForms) {
  Context& c = test::ctx();
  for (double w : {1.0, 0.25}) {
    ParameterSet ps(c);
    nets::DepthNet d(ps, {w, 256, 832});
    nets::MotionNet m(ps, {w, 256, 832, 2});
    nets::FlowNet f(ps, {w, 256, 832});
    EXPECT_EQ(d.param_count(), depth_net_count(w, true)) << "width " << w;
    EXPECT_EQ(m.param_count(), motion_net_count(w, 2)) << "width " << w;
    EXPECT_EQ(f.param_count(), flow_net_count(w)) << "width " << w;
    EXPECT_EQ(ps.count(), d.param_count() + m.param_count() + f.param_count());
  }
  // The PWC-Net paper reports 8.75 M parameters (two convs per pyramid level, as built here).
  EXPECT_NEAR(double(flow_net_count(1.0)), 8.75e6, 0.01e6);
}

TEST(Nets, OutputShapesAtTwoSizesAndWidths) {
  Context& c = test::ctx();
  for (auto [h, w] : {std::pair<int64_t, int64_t>{64, 128}, {128, 192}})
    for (double width : {0.125, 0.25}) {
      ParameterSet ps(c);
      nets::DepthNet d(ps, {width, h, w});
      nets::MotionNet m(ps, {width, h, w, 2});
      nets::FlowNet f(ps, {width, h, w});
      ps.materialize();
      Graph g(c);
      Tensor img = g.input(Shape{2, 3, h, w}, "img"), a = g.input(Shape{2, 3, h, w}, "a"), b = g.input(Shape{2, 3, h, w}, "b");
      auto dep = d.forward(g, img, nets::Mode::Train);
      ASSERT_EQ(dep.depth.size(), 4u);
      ASSERT_EQ(dep.edges.size(), 4u);
      for (int s = 0; s < 4; ++s) {
        EXPECT_EQ(dep.depth[size_t(s)].shape(), (Shape{2, 2, h >> s, w >> s}));
        EXPECT_EQ(dep.edges[size_t(s)].shape(), (Shape{2, 1, h >> s, w >> s}));
      }
      auto mo = m.forward(g, img, {a, b}, nets::Mode::Train);
      ASSERT_EQ(mo.pose.size(), 2u);
      EXPECT_EQ(mo.pose[0].shape(), (Shape{2, 6}));
      for (int s = 0; s < 4; ++s) EXPECT_EQ(mo.mask[size_t(s)].shape(), (Shape{2, 2, h >> s, w >> s}));
      auto fl = f.forward(g, a, b);
      ASSERT_EQ(fl.levels.size(), 5u);
      for (int l = 2; l <= 6; ++l) EXPECT_EQ(fl.levels[size_t(l - 2)].shape(), (Shape{2, 2, h >> l, w >> l}));
      EXPECT_EQ(fl.full.shape(), (Shape{2, 2, h, w}));
    }
}

TEST(Nets, BadSizesAreRejected) {
  ParameterSet ps(test::ctx());
  EXPECT_THROW(nets::DepthNet(ps, {1.0, 100, 832}), Error);
  EXPECT_THROW(nets::MotionNet(ps, {1.0, 256, 830, 2}), Error);
  EXPECT_THROW(nets::FlowNet(ps, {1.0, 96, 128}), Error);  // 96 is not a multiple of 64
  ParameterSet ok(test::ctx());
  nets::DepthNet d(ok, {0.125, 64, 64});
  ok.materialize();
  Graph g(test::ctx());
  EXPECT_THROW(d.forward(g, g.input(Shape{1, 3, 64, 96}, "wrong"), nets::Mode::Train), Error);
}

TEST(Nets, InitialisationIsSeeded) {
  Context& c = test::ctx();
  auto weights = [&](uint64_t seed) {
    ParameterSet ps(c);
    nets::MotionNet m(ps, {0.125, 64, 64, 2});
    ps.materialize();
    nets::init_parameters(ps, seed);
    std::vector<float> all;
    for (const Tensor& p : ps.params()) {
      auto v = p.download(c);
      all.insert(all.end(), v.begin(), v.end());
    }
    return all;
  };
  auto a = weights(1), b = weights(1), d = weights(2);
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * 4), 0);
  EXPECT_NE(a, d);
}

// For each named parameter tensor w with analytic gradient g: the directional derivative of
// the float32 device loss along g, by central differences, must equal |g|^2. Moving a whole
// tensor along its gradient gives a change of the loss far above float32 rounding, and the
// ReLU kinks that make single-entry differences erratic average out; a wrong or missing
// gradient path into the tensor shows up as a mismatch.
void check_net_gradients(ParameterSet& ps, Graph& g, const Tensor& loss, const std::vector<std::string>& names) {
  Context& c = test::ctx();
  g.run();
  for (const std::string& name : names) {
    const Tensor& p = ps.get(name);
    const auto w = p.download(c);
    const auto grad = g.read(g.grad(p));
    double gg = 0, ww = 0;
    for (size_t i = 0; i < w.size(); ++i) {
      gg += double(grad[i]) * grad[i];
      ww += double(w[i]) * w[i];
    }
    ASSERT_GT(gg, 0.0) << name << " has a zero gradient";
    auto loss_at = [&](double eps) {
      auto v = w;
      for (size_t i = 0; i < v.size(); ++i) v[i] = float(double(w[i]) + eps * grad[i]);
      p.upload(c, v);
      g.run();
      return double(g.read(loss)[0]);
    };
    // Step length 0.1 % of |w|; 0.3 % of sqrt(n) for zero-initialised tensors (biases).
    const double eps = (ww > 0 ? 1e-3 * std::sqrt(ww) : 3e-3 * std::sqrt(double(w.size()))) / std::sqrt(gg);
    const double fd1 = (loss_at(eps) - loss_at(-eps)) / (2 * eps);
    const double fd2 = (loss_at(eps / 3) - loss_at(-eps / 3)) / (2 * eps / 3);
    p.upload(c, w);
    // The longer step also sees the curvature (ReLU kinks crossed): 10 %; the shorter one 6 %.
    EXPECT_NEAR(fd1, gg, 0.10 * gg) << name << ": |g|^2 = " << gg << ", difference quotients " << fd1 << ", " << fd2;
    EXPECT_NEAR(fd2, gg, 0.06 * gg) << name << ": |g|^2 = " << gg << ", difference quotients " << fd1 << ", " << fd2;
  }
}

// Batch norm with batch statistics over a handful of values (the deepest levels of a 64x64
// input hold one pixel per image: two values per channel at batch 2) is a step of width
// sqrt(eps) whose exact gradient no finite step reproduces. The whole-net check therefore
// runs batch norm in inference mode (freshly initialised running averages); training-mode
// batch norm has its own exact test in tests/ops.
TEST(Nets, DepthNetGradientsMatchFiniteDifferences) {
  Context& c = test::ctx();
  ParameterSet ps(c);
  nets::DepthNet net(ps, {0.125, 64, 64});
  ps.materialize();
  nets::init_parameters(ps, 5);
  const auto image = test::random_tensor(Shape{2, 3, 64, 64}, 6, 0.f, 1.f);
  Graph g(c);
  g.use_parameters(ps);
  Tensor img = g.input(image.shape, "img");
  auto out = net.forward(g, img, nets::Mode::Infer);
  Tensor wmap = g.input(out.depth[0].shape(), "w");
  // On disparity (1 / depth, affine in the sigmoid): depth itself is 1/x-steep near max_depth.
  Tensor disp = ops::reciprocal(g, out.depth[0]);
  Tensor loss = ops::add(g, ops::mean(g, ops::mul(g, disp, wmap)), ops::mean(g, out.edges[1]));
  g.fetch(loss);
  g.backward(loss);
  const std::vector<std::string> names = {"depth.enc1.a.conv.weight", "depth.enc3.b.bn.weight", "depth.enc2.b.conv.weight",
                                          "depth.dec.level3.up.upconv.weight", "depth.dec.level1.out.conv.bias",
                                          "depth.edge.level2.iconv.conv.weight"};
  for (const auto& n : names) g.fetch(g.grad(ps.get(n)));
  g.set_input(img, image.data);
  g.set_input(wmap, test::random_tensor(wmap.shape(), 7).data);
  check_net_gradients(ps, g, loss, names);
}

TEST(Nets, MotionNetGradientsMatchFiniteDifferences) {
  Context& c = test::ctx();
  ParameterSet ps(c);
  nets::MotionNet net(ps, {0.125, 64, 64, 2});
  ps.materialize();
  nets::init_parameters(ps, 8);
  Graph g(c);
  g.use_parameters(ps);
  Tensor t = g.input(Shape{2, 3, 64, 64}, "t"), a = g.input(Shape{2, 3, 64, 64}, "a"), b = g.input(Shape{2, 3, 64, 64}, "b");
  auto out = net.forward(g, t, {a, b}, nets::Mode::Infer);  // inference-mode batch norm, as for DepthNet
  Tensor wpose = g.input(Shape{2, 6}, "wp"), wmask = g.input(out.mask[1].shape(), "wm");
  Tensor loss = ops::add(g, ops::sum(g, ops::mul(g, ops::sub(g, out.pose[0], out.pose[1]), wpose)),
                         ops::mean(g, ops::mul(g, out.mask[1], wmask)));
  g.fetch(loss);
  g.backward(loss);
  const std::vector<std::string> names = {"motion.enc1.conv.weight", "motion.enc6.bn.weight", "motion.pose.conv.weight",
                                          "motion.mask3.iconv.conv.weight", "motion.mask5.up.upconv.weight"};
  for (const auto& n : names) g.fetch(g.grad(ps.get(n)));
  uint32_t seed = 1;
  for (const Tensor& x : {t, a, b}) g.set_input(x, test::random_tensor(x.shape(), seed++, 0.f, 1.f).data);
  g.set_input(wpose, test::random_tensor(wpose.shape(), 9).data);
  g.set_input(wmask, test::random_tensor(wmask.shape(), 10).data);
  check_net_gradients(ps, g, loss, names);
}

TEST(Nets, FlowNetGradientsMatchFiniteDifferences) {
  Context& c = test::ctx();
  ParameterSet ps(c);
  nets::FlowNet net(ps, {0.125, 64, 64});
  ps.materialize();
  nets::init_parameters(ps, 11);
  Graph g(c);
  g.use_parameters(ps);
  Tensor a = g.input(Shape{1, 3, 64, 64}, "a"), b = g.input(Shape{1, 3, 64, 64}, "b");
  auto out = net.forward(g, a, b);
  Tensor w = g.input(out.full.shape(), "w"), w4 = g.input(out.levels[2].shape(), "w4");
  Tensor loss = ops::add(g, ops::mean(g, ops::mul(g, out.full, w)), ops::mean(g, ops::mul(g, out.levels[2], w4)));
  g.fetch(loss);
  g.backward(loss);
  const std::vector<std::string> names = {"flow.pyr1.a.conv.weight", "flow.pyr4.b.conv.bias", "flow.est5.conv2.conv.weight",
                                          "flow.est3.up_feat.upconv.weight", "flow.context2.conv.weight",
                                          "flow.est2.predict.conv.bias"};
  for (const auto& n : names) g.fetch(g.grad(ps.get(n)));
  g.set_input(a, test::random_tensor(a.shape(), 12, 0.f, 1.f).data);
  g.set_input(b, test::random_tensor(b.shape(), 13, 0.f, 1.f).data);
  g.set_input(w, test::random_tensor(w.shape(), 14).data);
  g.set_input(w4, test::random_tensor(w4.shape(), 15).data);
  check_net_gradients(ps, g, loss, names);
}

TEST(Nets, DepthNetOverfitsAFixedDepthMap) {
  Context& c = test::ctx();
  ParameterSet ps(c);
  nets::DepthNet net(ps, {0.25, 64, 64, 0.5f, 50.0f, false});
  ps.materialize();
  nets::init_parameters(ps, 11);
  Adam adam(ps, {2e-3f});
  Graph g(c);
  g.use_parameters(ps);
  Tensor img = g.input(Shape{2, 3, 64, 64}, "img"), target = g.input(Shape{2, 2, 64, 64}, "target");
  auto out = net.forward(g, img, nets::Mode::Train);
  Tensor loss = ops::mean(g, ops::square(g, ops::sub(g, out.depth[0], target)));
  g.fetch(loss);
  g.backward(loss);
  adam.record_step(g);
  g.set_input(img, test::random_tensor(img.shape(), 12, 0.f, 1.f).data);
  // A smooth depth ramp from 3 m to 12 m.
  std::vector<float> t(size_t(target.numel()));
  for (size_t i = 0; i < t.size(); ++i) t[i] = 3.0f + 9.0f * float((i / 64) % 64) / 63.0f;
  g.set_input(target, t);
  float first = 0, last = 0;
  for (int it = 0; it < 150; ++it) {
    g.run();
    last = g.read(loss)[0];
    if (it == 0) first = last;
  }
  EXPECT_LT(last * 20, first) << first << " -> " << last;
}

TEST(Nets, FlowNetLearnsAFixedTranslation) {
  Context& c = test::ctx();
  ParameterSet ps(c);
  nets::FlowNet net(ps, {0.25, 64, 64});
  ps.materialize();
  nets::init_parameters(ps, 21);
  Adam adam(ps, {1e-3f});
  Graph g(c);
  g.use_parameters(ps);
  Tensor a = g.input(Shape{1, 3, 64, 64}, "a"), b = g.input(Shape{1, 3, 64, 64}, "b");
  Tensor target = g.input(Shape{1, 2, 64, 64}, "target");
  auto out = net.forward(g, a, b);
  Tensor loss = ops::mean(g, ops::square(g, ops::sub(g, out.full, target)));
  g.fetch(loss);
  g.backward(loss);
  adam.record_step(g);
  // b is a shifted by (3, 2) pixels: the flow from a to b is (3, 2) everywhere.
  auto img = test::random_tensor(Shape{1, 3, 64, 64}, 22, 0.f, 1.f);
  std::vector<float> shifted(img.data.size(), 0.5f);
  for (int ch = 0; ch < 3; ++ch)
    for (int y = 2; y < 64; ++y)
      for (int x = 3; x < 64; ++x) shifted[size_t((ch * 64 + y) * 64 + x)] = img.data[size_t((ch * 64 + y - 2) * 64 + x - 3)];
  std::vector<float> t(size_t(target.numel()));
  for (size_t i = 0; i < t.size(); ++i) t[i] = i < t.size() / 2 ? 3.0f : 2.0f;
  g.set_input(a, img.data);
  g.set_input(b, shifted);
  g.set_input(target, t);
  float first = 0, last = 0;
  for (int it = 0; it < 150; ++it) {
    g.run();
    last = g.read(loss)[0];
    if (it == 0) first = last;
  }
  EXPECT_LT(last * 20, first) << first << " -> " << last;
}

TEST(Nets, CheckpointRoundTripOfAllThreeNets) {
  Context& c = test::ctx();
  auto build = [&](ParameterSet& ps) {
    nets::DepthNet d(ps, {0.125, 64, 64});
    nets::MotionNet m(ps, {0.125, 64, 64, 2});
    nets::FlowNet f(ps, {0.125, 64, 64});
    ps.materialize();
  };
  ParameterSet a(c), b(c);
  build(a);
  build(b);
  nets::init_parameters(a, 31);
  nets::init_parameters(b, 32);
  const auto file = std::filesystem::temp_directory_path() / ("epc-nets-" + std::to_string(::getpid()) + ".safetensors");
  save_checkpoint(file, a, {{"net", "all"}});
  load_checkpoint(file, b);
  for (size_t i = 0; i < a.params().size(); ++i) {
    auto x = a.params()[i].download(c), y = b.params()[i].download(c);
    ASSERT_EQ(std::memcmp(x.data(), y.data(), x.size() * 4), 0) << a.params()[i].name();
  }
  std::filesystem::remove(file);
}

}  // namespace
}  // namespace epc
