// parse_motion (hmp/motion_parser.hpp) as composed: on a static scene (a fronto-parallel
// plane, the camera moving towards it, flow = the rigid flow of the camera motion) the 3-D
// motion M is the camera-induced M_b and the object motion M_d vanishes away from the border;
// M_d is M - M_b; and without F_s->t (inference) the same results come out, without V.
#include <gtest/gtest.h>

#include <cmath>

#include "engine/graph.hpp"
#include "hmp/geometry.hpp"
#include "hmp/motion_parser.hpp"
#include "tests/support/test_env.hpp"

namespace epc {
namespace {

constexpr int64_t kH = 24, kW = 32;
constexpr float kZ = 10.0f, kForward = 0.5f;  // plane depth and camera advance (m)

struct Parsed {
  std::vector<float> scene, background, object, visibility;
  bool has_visibility = false;
};

Parsed parse(bool with_backward_flow) {
  Context& c = test::ctx();
  Graph g(c);
  const Tensor depth_t = g.input({1, 1, kH, kW}, "depth_t"), depth_s = g.input({1, 1, kH, kW}, "depth_s");
  const Tensor T = g.input({1, 4, 4}, "T"), Tinv = g.input({1, 4, 4}, "T_inv"), K = g.input({1, 4}, "K");
  // X_s = X_t - (0, 0, d): every point of the plane ends up at depth Z - d.
  const Tensor flow_ts = hmp::rigid_flow(g, depth_t, T, K);
  const Tensor flow_st = with_backward_flow ? hmp::rigid_flow(g, depth_s, Tinv, K) : Tensor();
  const hmp::MotionParse r = hmp::parse_motion(g, depth_t, depth_s, flow_ts, flow_st, T, K);
  for (const Tensor& t : {r.scene_flow, r.background, r.object}) g.fetch(t);
  if (r.visibility.defined()) g.fetch(r.visibility);
  g.set_input(depth_t, std::vector<float>(size_t(kH * kW), kZ));
  g.set_input(depth_s, std::vector<float>(size_t(kH * kW), kZ - kForward));
  auto translation = [](float tz) {
    return std::vector<float>{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, tz, 0, 0, 0, 1};
  };
  g.set_input(T, translation(-kForward));
  g.set_input(Tinv, translation(kForward));
  g.set_input(K, std::vector<float>{40.0f, 40.0f, 15.5f, 11.5f});
  g.run();
  Parsed p;
  p.scene = g.read(r.scene_flow);
  p.background = g.read(r.background);
  p.object = g.read(r.object);
  p.has_visibility = r.visibility.defined();
  if (p.has_visibility) p.visibility = g.read(r.visibility);
  return p;
}

TEST(MotionParser, AStaticSceneHasNoObjectMotion) {
  const Parsed p = parse(true);
  const size_t plane = size_t(kH * kW);
  size_t checked = 0;
  for (int64_t y = 2; y < kH - 2; ++y)
    for (int64_t x = 2; x < kW - 2; ++x) {  // p + F stays inside the image (|F| < 1 px here)
      const size_t i = size_t(y * kW + x);
      for (size_t ch = 0; ch < 3; ++ch) {
        EXPECT_NEAR(p.scene[ch * plane + i], p.background[ch * plane + i], 1e-4) << x << "," << y << " ch " << ch;
        EXPECT_NEAR(p.object[ch * plane + i], 0.0f, 1e-4) << x << "," << y << " ch " << ch;
      }
      EXPECT_NEAR(p.background[2 * plane + i], -kForward, 1e-5);
      EXPECT_EQ(p.visibility[i], 1.0f) << "every point of the plane stays in view";
      ++checked;
    }
  EXPECT_GT(checked, plane / 2);
  for (size_t i = 0; i < p.object.size(); ++i) EXPECT_EQ(p.object[i], p.scene[i] - p.background[i]) << i;
}

TEST(MotionParser, WithoutTheBackwardFlowTheSameMotionAndNoVisibility) {
  const Parsed with = parse(true), without = parse(false);
  EXPECT_TRUE(with.has_visibility);
  EXPECT_FALSE(without.has_visibility);
  EXPECT_EQ(with.scene, without.scene);
  EXPECT_EQ(with.background, without.background);
  EXPECT_EQ(with.object, without.object);
}

}  // namespace
}  // namespace epc
