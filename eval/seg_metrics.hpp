#pragma once
// Moving-object segmentation against KITTI 2015 obj_map (moving = obj_map > 0), with the
// metrics of FCN (Long et al. 2015, sec. 5) that the paper's Table 4 reports, over the two
// classes {static, moving}. With n_ij the pixels of class i predicted as j, t_i = sum_j n_ij:
//   pixel accuracy    sum_i n_ii / sum_i t_i
//   mean accuracy     (1 / n_cl) sum_i n_ii / t_i
//   mean IoU          (1 / n_cl) sum_i n_ii / (t_i + sum_j n_ji - n_ii)
//   f.w. IoU          (sum_k t_k)^-1 sum_i t_i n_ii / (t_i + sum_j n_ji - n_ii)
// The confusion matrix is accumulated over all pixels of all images (as FCN's score script
// does); a class absent from both ground truth and prediction is left out of the means
// (NumPy's nanmean in FCN's code).
//
// Baseline masks: a fixed threshold, or a two-component 1-D Gaussian mixture fit by EM per
// image (fit_two_gaussians) whose higher-mean component is "moving".
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace epc::eval {

class BinaryConfusion {
 public:
  // pred, gt: nonzero = moving; valid (optional): nonzero = scored.
  void add(const uint8_t* pred, const uint8_t* gt, size_t count, const uint8_t* valid = nullptr);
  uint64_t count(int gt_class, int pred_class) const { return n_[size_t(gt_class)][size_t(pred_class)]; }
  void set(int gt_class, int pred_class, uint64_t value) { n_[size_t(gt_class)][size_t(pred_class)] = value; }
  uint64_t total() const { return n_[0][0] + n_[0][1] + n_[1][0] + n_[1][1]; }

 private:
  std::array<std::array<uint64_t, 2>, 2> n_{};  // [ground truth][prediction], 0 static, 1 moving
};

struct SegMetrics {
  double pixel_acc = 0, mean_acc = 0, mean_iou = 0, fw_iou = 0;
  uint64_t pixels = 0;
};
SegMetrics seg_metrics(const BinaryConfusion& confusion);

// mask[i] = values[i] > threshold.
std::vector<uint8_t> threshold_mask(const std::vector<float>& values, float threshold);

struct TwoGaussians {
  std::array<double, 2> weight{}, mean{}, variance{};  // component 1 has the larger mean
  int iterations = 0;
  bool converged = false;
  bool degenerate = false;  // the values have (almost) no spread: one mode, nothing moves
};
// EM for a 2-component 1-D Gaussian mixture. Initialised with the means at the 10th and 90th
// percentiles and the overall variance; each variance is floored at 1e-6 of the overall
// variance (and an absolute 1e-12) so that a component on a block of identical values (the
// exact zeros of a static background) does not collapse to a singularity.
TwoGaussians fit_two_gaussians(const std::vector<float>& values, int max_iterations = 200, double tolerance = 1e-8);
// mask[i] = posterior of the higher-mean component > 0.5 (all 0 when degenerate).
std::vector<uint8_t> gmm_moving_mask(const std::vector<float>& values, const TwoGaussians& gmm);

}  // namespace epc::eval
