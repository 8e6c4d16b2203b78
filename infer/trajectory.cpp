#include "infer/trajectory.hpp"

namespace epc::infer {

void Trajectory::advance(const Eigen::Isometry3d& transform_t_to_next) {
  // T^-1 = [R^T, -R^T t]. R^T t and the 4x4 product sum over k in order, as poses.txt always
  // had it; Isometry3d's inverse() and operator* go through 3x3 products, which sum the third
  // row in another order.
  const auto R = transform_t_to_next.linear();
  Eigen::Isometry3d inverse = Eigen::Isometry3d::Identity();
  inverse.linear() = R.transpose();
  inverse.translation() = -(R.transpose() * transform_t_to_next.translation());
  pose_.matrix() = pose_.matrix() * inverse.matrix();
}

}  // namespace epc::infer
