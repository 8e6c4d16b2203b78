#pragma once
// Camera poses: the relative motion MotionNet predicts (T_t->t+1, X_{t+1} = R X_t + t) chained
// into camera-to-world poses, written in KITTI odometry format (the first frame is the world).
#include <array>

#include "data/kitti_io.hpp"

namespace epc::infer {

using Mat4 = std::array<double, 16>;  // row-major

Mat4 identity4();
Mat4 mul4(const Mat4& a, const Mat4& b);
// Inverse of a rigid transform [R t; 0 1]: [R^T, -R^T t; 0 1].
Mat4 invert_rigid(const Mat4& t);
data::Pose34 to_pose34(const Mat4& m);  // the first three rows

// Camera-to-world pose of each frame: pose_0 = I, pose_{t+1} = pose_t * inverse(T_t->t+1)
// (a point X_{t+1} of camera t+1 is X_t = T^-1 X_{t+1} in camera t).
class Trajectory {
 public:
  void restart() { pose_ = identity4(); }
  const Mat4& pose() const { return pose_; }
  void advance(const Mat4& transform_t_to_next) { pose_ = mul4(pose_, invert_rigid(transform_t_to_next)); }

 private:
  Mat4 pose_ = identity4();
};

}  // namespace epc::infer
