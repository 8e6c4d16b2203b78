#pragma once
// Absolute trajectory error on short snippets, SfMLearner's protocol (Zhou et al. 2017,
// kitti_eval/eval_pose.py, compute_ate): for each window of `snippet_length` consecutive
// frames, both trajectories are re-expressed relative to the window's first frame
// (P_0^-1 P_i), the predicted positions are shifted so that the first ones coincide and
// scaled by the least-squares factor s = sum(gt . pred) / sum(pred . pred); the snippet's error
// is sqrt(sum_i |s pred_i - gt_i|^2) / N. That is SfMLearner's formula exactly: the root of
// the summed squares divided by N, not the root of the mean (which would be sqrt(N) times
// larger); numbers comparable with the literature need it. Windows slide by one frame (every
// target frame with two neighbours on each side, as SfMLearner's test snippets).
#include <Eigen/Geometry>
#include <cstddef>
#include <vector>

namespace epc::eval {

// Error (naming the sizes) unless both have the same N >= 2 frames.
double snippet_ate(const std::vector<Eigen::Isometry3d>& gt, const std::vector<Eigen::Isometry3d>& pred);

struct AteResult {
  double mean = 0, stddev = 0;  // over snippets; stddev as NumPy's np.std (population)
  size_t snippets = 0;
  std::vector<double> per_snippet;
};
// gt, pred: whole trajectories (camera-to-world, KITTI odometry), one pose per frame, same
// length. Error if they differ in length or are shorter than one snippet.
AteResult trajectory_ate(const std::vector<Eigen::Isometry3d>& gt, const std::vector<Eigen::Isometry3d>& pred,
                         size_t snippet_length = 5);

// P_a^-1 * P_b = [R_a^T R_b | R_a^T (t_b - t_a)] for rigid poses.
Eigen::Isometry3d relative_pose(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b);

}  // namespace epc::eval
