#include "eval/monocular_ambiguity.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace epc::eval {

StaticExplanation static_explanation(const Eigen::Matrix3d& K, const Eigen::Isometry3d& T, double x, double y,
                                     double flow_u, double flow_v, double tolerance, double max_depth) {
  // The static point d r (r = K^-1 (x, y, 1)) is at a d + b in frame t+1 (a = R r, b = t); its
  // image is (u, v) where a_x d + b_x = u' (a_z d + b_z) with u' = K^-1 of the observed end
  // point, and likewise for v: two linear equations in d, solved in the least-squares sense.
  const Eigen::Vector3d r = K.inverse() * Eigen::Vector3d(x, y, 1.0);
  const Eigen::Vector3d a = T.linear() * r, b = T.translation();
  const Eigen::Vector3d end = K.inverse() * Eigen::Vector3d(x + flow_u, y + flow_v, 1.0);
  const Eigen::Vector2d A(a.x() - end.x() * a.z(), a.y() - end.y() * a.z());
  const Eigen::Vector2d B(end.x() * b.z() - b.x(), end.y() * b.z() - b.y());
  auto distance = [&](const Eigen::Vector3d& point) {
    const Eigen::Vector3d image = K * point;
    return std::hypot(image.x() / image.z() - (x + flow_u), image.y() / image.z() - (y + flow_v));
  };
  StaticExplanation e;
  double nearest = std::numeric_limits<double>::infinity();
  if (A.squaredNorm() >= 1e-18) {  // else p + F is the epipole's image: no depth follows
    e.depth = A.dot(B) / A.squaredNorm();
    const Eigen::Vector3d moved = a * e.depth + b;
    if (e.depth > 0 && e.depth <= max_depth && moved.z() > 0) {
      nearest = distance(moved);
      e.explained = nearest <= tolerance;
    }
  }
  if (!e.explained && a.z() > 0) {  // the ray's point at infinity is in front of camera t+1
    const double r = distance(a);
    e.at_infinity = r <= tolerance;
    nearest = std::min(nearest, r);
  }
  e.residual = nearest;
  return e;
}

MotionClass classify(const StaticExplanation& e, double true_depth) {
  if (!e.explained) return e.at_infinity ? MotionClass::at_infinity : MotionClass::unexplained;
  if (e.depth < 0.9 * true_depth) return MotionClass::nearer;
  if (e.depth > 1.1 * true_depth) return MotionClass::farther;
  return MotionClass::alike;
}

const char* motion_class_name(MotionClass c) {
  switch (c) {
    case MotionClass::nearer: return "D' < 0.9 D";
    case MotionClass::alike: return "D' within 10 % of D";
    case MotionClass::farther: return "D' > 1.1 D";
    case MotionClass::at_infinity: return "D' at infinity";
    case MotionClass::unexplained: return "no static D'";
  }
  return "?";
}

}  // namespace epc::eval
