// The static explanation of a flow (eval/monocular_ambiguity.hpp) on points whose motion is
// known in closed form: a camera driving forward 1 m and points moving along its path or
// across it.
#include <gtest/gtest.h>

#include "eval/monocular_ambiguity.hpp"

namespace {

using namespace epc::eval;

const Eigen::Matrix3d kK = (Eigen::Matrix3d() << 100, 0, 40, 0, 100, 30, 0, 0, 1).finished();

// The camera moves 1 m forward: X_t+1 = X_t - (0, 0, 1) for a static point.
Eigen::Isometry3d forward_one_metre() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(0, 0, -1);
  return T;
}

// The flow at pixel (x, y) of a point at depth D that moves by `motion` (metres, world = camera t).
Eigen::Vector2d flow_of(double x, double y, double D, const Eigen::Vector3d& motion) {
  const Eigen::Vector3d X = kK.inverse() * Eigen::Vector3d(x, y, 1) * D;
  const Eigen::Vector3d q = kK * (forward_one_metre() * (X + motion));
  return {q.x() / q.z() - x, q.y() / q.z() - y};
}

TEST(MonocularAmbiguity, MotionAlongThePathLooksStaticAtAnotherDepth) {
  const double x = 55, y = 42, D = 8;
  struct Case {
    double speed;  // metres per frame along +z; the camera does 1
    MotionClass expected;
    double ratio;  // D' / D: the camera's step over the relative step towards it
  };
  for (const Case c : {Case{0.0, MotionClass::alike, 1.0}, Case{0.5, MotionClass::farther, 2.0},
                       Case{-1.0, MotionClass::nearer, 0.5}, Case{0.75, MotionClass::farther, 4.0}}) {
    const Eigen::Vector2d f = flow_of(x, y, D, {0, 0, c.speed});
    const StaticExplanation e = static_explanation(kK, forward_one_metre(), x, y, f.x(), f.y());
    ASSERT_TRUE(e.explained) << c.speed;
    EXPECT_NEAR(e.depth / D, c.ratio, 1e-9) << c.speed;
    EXPECT_LT(e.residual, 1e-9);
    EXPECT_EQ(classify(e, D), c.expected) << c.speed;
  }
}

TEST(MonocularAmbiguity, PullingAwayOrCrossingHasNoStaticExplanation) {
  const double x = 55, y = 42, D = 8;
  // Faster than the camera: the point recedes, which only a depth beyond infinity would give:
  // 1.1 px towards the focus of expansion at 8 m, 0.02 px at 40 m (within the tolerance of
  // the static point at infinity).
  Eigen::Vector2d f = flow_of(x, y, D, {0, 0, 1.5});
  StaticExplanation e = static_explanation(kK, forward_one_metre(), x, y, f.x(), f.y());
  EXPECT_FALSE(e.explained);
  EXPECT_FALSE(e.at_infinity);
  EXPECT_NEAR(e.residual, f.norm(), 1e-9);  // no rotation: the point at infinity is p itself
  EXPECT_EQ(classify(e, D), MotionClass::unexplained);
  f = flow_of(x, y, 40, {0, 0, 1.05});
  e = static_explanation(kK, forward_one_metre(), x, y, f.x(), f.y());
  EXPECT_FALSE(e.explained);
  EXPECT_TRUE(e.at_infinity);
  EXPECT_LT(e.residual, 0.05);
  EXPECT_EQ(classify(e, 40), MotionClass::at_infinity);
  // Crossing at 1 m per frame: off the epipolar line by pixels.
  f = flow_of(x, y, D, {1.0, 0, 0});
  e = static_explanation(kK, forward_one_metre(), x, y, f.x(), f.y());
  EXPECT_FALSE(e.explained);
  EXPECT_GT(e.residual, 5.0);
  // The same within a tolerance large enough to hide it.
  EXPECT_TRUE(static_explanation(kK, forward_one_metre(), x, y, f.x(), f.y(), 50.0).explained);
  // At the focus of expansion every depth gives the same (zero) flow: no depth follows.
  e = static_explanation(kK, forward_one_metre(), 40, 30, 0, 0);
  EXPECT_FALSE(e.explained);
}

TEST(MonocularAmbiguity, ClassNames) {
  EXPECT_STREQ(motion_class_name(MotionClass::nearer), "D' < 0.9 D");
  EXPECT_STREQ(motion_class_name(MotionClass::at_infinity), "D' at infinity");
  EXPECT_STREQ(motion_class_name(MotionClass::unexplained), "no static D'");
}

}  // namespace
