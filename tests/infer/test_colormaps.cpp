// Colour maps: the Middlebury wheel at known vectors, magma's ends, the motion colours.
#include <gtest/gtest.h>

#include "data/colormaps.hpp"

namespace epc::infer {
namespace {

void expect_rgb(const data::RGB8& c, int r, int g, int b, int tol = 0) {
  EXPECT_NEAR(c[0], r, tol);
  EXPECT_NEAR(c[1], g, tol);
  EXPECT_NEAR(c[2], b, tol);
}

TEST(FlowWheel, KnownDirections) {
  expect_rgb(data::flow_wheel_color(0, 0), 255, 255, 255);      // no motion: white
  expect_rgb(data::flow_wheel_color(1, 0), 255, 0, 0);          // right: red (wheel entry 0)
  expect_rgb(data::flow_wheel_color(0, 1), 255, 229, 0, 1);     // down: between entries 13 and 14 (yellow)
  expect_rgb(data::flow_wheel_color(-1, 0), 0, 209, 255);       // left: entry 27 (cyan-blue)
  expect_rgb(data::flow_wheel_color(0, -1), 88, 0, 255, 1);     // up: between entries 40 and 41 (violet)
}

TEST(FlowWheel, RadiusSetsSaturation) {
  expect_rgb(data::flow_wheel_color(0.5f, 0), 255, 127, 127);   // half way to the rim: half saturated
  expect_rgb(data::flow_wheel_color(2.0f, 0), 191, 0, 0);       // beyond the rim: 75 % brightness
}

TEST(FlowWheel, ColorizeNormalisesByTheLargestVector) {
  data::Map flow(2, 1, 2);
  flow.at(0, 0, 0) = 4;  // (4, 0): the largest, the rim
  flow.at(0, 0, 1) = 2;  // (2, 0): half way
  const data::ImageRGB img = data::colorize_flow(flow);
  ASSERT_EQ(img.rgb.size(), 6u);
  EXPECT_EQ(img.rgb[0], 255);
  EXPECT_EQ(img.rgb[1], 0);
  EXPECT_NEAR(img.rgb[4], 127, 1);
}

TEST(Magma, Ends) {
  // Matplotlib's table values; the polynomial fit is within 6 / 255 of them.
  expect_rgb(data::magma(0.0f), 0, 0, 4, 6);         // (0.0015, 0.0005, 0.0139)
  expect_rgb(data::magma(1.0f), 252, 253, 191, 6);   // (0.987, 0.991, 0.750)
  expect_rgb(data::magma(0.5f), 183, 55, 121, 6);    // (0.716, 0.215, 0.475)
}

TEST(Magma, NearIsBright) {
  data::Map depth(2, 1, 1);
  depth.data = {1.0f, 50.0f};
  const data::ImageRGB img = data::colorize_depth(depth);
  EXPECT_GT(int(img.rgb[0]) + img.rgb[1] + img.rgb[2], int(img.rgb[3]) + img.rgb[4] + img.rgb[5]);
}

TEST(MotionColors, GreyAtRestSaturatedAtRange) {
  data::Map m(2, 1, 3);
  m.at(0, 0, 1) = 2.0f;   // x = +range
  m.at(2, 0, 1) = -5.0f;  // z far below -range: clamped
  const data::ImageRGB img = data::colorize_motion(m, 2.0f);
  EXPECT_EQ(img.rgb[0], 128);
  EXPECT_EQ(img.rgb[1], 128);
  EXPECT_EQ(img.rgb[2], 128);
  EXPECT_EQ(img.rgb[3], 255);
  EXPECT_EQ(img.rgb[4], 128);
  EXPECT_EQ(img.rgb[5], 1);
}

}  // namespace
}  // namespace epc::infer
