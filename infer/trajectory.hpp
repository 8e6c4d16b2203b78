#pragma once
// Camera poses: the relative motion MotionNet predicts (T_t->t+1, X_{t+1} = R X_t + t) chained
// into camera-to-world poses, written in KITTI odometry format (the first frame is the world).
#include <Eigen/Geometry>

namespace epc::infer {

// Camera-to-world pose of each frame: pose_0 = I, pose_{t+1} = pose_t * inverse(T_t->t+1)
// (a point X_{t+1} of camera t+1 is X_t = T^-1 X_{t+1} in camera t).
class Trajectory {
 public:
  void restart() { pose_.setIdentity(); }
  const Eigen::Isometry3d& pose() const { return pose_; }
  void advance(const Eigen::Isometry3d& transform_t_to_next);

 private:
  Eigen::Isometry3d pose_ = Eigen::Isometry3d::Identity();
};

}  // namespace epc::infer
