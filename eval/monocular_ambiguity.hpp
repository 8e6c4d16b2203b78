#pragma once
// The monocular ambiguity of moving points (EPC sec. 3.3, Fig. 3): seen by one moving camera, a
// point moving in the world can look exactly like a static point at another depth. For pixel
// p = (x, y) of frame t with its true flow F and the true camera motion T (X_t+1 = T X_t), the
// static depth D' is the depth along p's ray whose static point projects closest to p + F in
// frame t+1 (least squares over the two image coordinates). A car driving along the camera's
// path has such a D' exactly: nearer than its true depth D when it comes towards the camera,
// farther when it goes the same way more slowly, and none (only beyond infinity) when it pulls
// away. Photometric losses of two frames cannot tell such a car from that static point; only a
// second view at the same time (the stereo pair) can. Only what no static point explains,
// beyond a tolerance, is evidence of motion that two monocular frames carry.
#include <cstdint>

#include <Eigen/Geometry>

namespace epc::eval {

struct StaticExplanation {
  double depth = 0;        // D' (metres, camera z); meaningful where explained
  double residual = 0;     // pixels between p + F and the image of the static point at D' (not
                           // explained: the nearer of that and the point at infinity; inf if neither)
  bool explained = false;  // D' in (0, max_depth], in front of both cameras, residual <= tolerance
  // Otherwise: p + F is within the tolerance of the image of p's ray at infinity (the camera's
  // rotation alone), as that of a point receding slowly is.
  bool at_infinity = false;
};
// K: the 3x3 intrinsics of both frames. tolerance: pixels.
StaticExplanation static_explanation(const Eigen::Matrix3d& K, const Eigen::Isometry3d& T, double x, double y,
                                     double flow_u, double flow_v, double tolerance = 0.5, double max_depth = 1000.0);

// A moving pixel by the static explanation of its flow, against its true depth D.
enum class MotionClass : uint8_t {
  nearer,       // D' < 0.9 D: towards the camera (oncoming traffic)
  alike,        // D' within 10 % of D: indistinguishable from static at its own depth
  farther,      // D' > 1.1 D: the same way as the camera, more slowly
  at_infinity,  // only a static point at infinity (or beyond) within the tolerance: pulling away slowly
  unexplained,  // no static point within the tolerance: pulling away fast, or off the epipolar line
};
constexpr int kMotionClasses = 5;
MotionClass classify(const StaticExplanation& e, double true_depth);
const char* motion_class_name(MotionClass c);  // "D' < 0.9 D", ...

}  // namespace epc::eval
