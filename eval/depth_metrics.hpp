#pragma once
// Monocular depth metrics as the standard KITTI evaluation computes them (Eigen et al. 2014;
// the code of monodepth / monodepth2 `evaluate_depth.py` and SfMLearner `eval_depth.py`):
// per image, over the valid ground-truth pixels, then averaged over images.
//
//   valid      gt finite, min_depth < gt < max_depth (and inside the Garg crop when asked)
//   pred       optionally multiplied by median(gt) / median(pred) over the valid pixels of
//              the image (median scaling, for monocular models whose scale is unknown), then
//              clamped to [min_depth, max_depth]
//   abs_rel    mean |gt - pred| / gt          sq_rel   mean (gt - pred)^2 / gt
//   rmse       sqrt mean (gt - pred)^2        rmse_log sqrt mean (log gt - log pred)^2
//   a_k        fraction with max(gt / pred, pred / gt) < 1.25^k, k = 1, 2, 3
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace epc::eval {

struct DepthEvalOptions {
  float min_depth = 1e-3f, max_depth = 80.0f;  // metres; the KITTI convention (80 m cap)
  bool median_scaling = false;                 // mono models: per-image median ratio
  bool garg_crop = false;                      // Eigen split: Garg et al.'s crop
};

struct DepthMetrics {
  double abs_rel = 0, sq_rel = 0, rmse = 0, rmse_log = 0, a1 = 0, a2 = 0, a3 = 0;
  size_t images = 0;  // images with at least one valid pixel (each weighs the same)
  size_t pixels = 0;  // valid pixels over all images
};

// Garg et al.'s crop as monodepth2 writes it: rows [y0, y1), columns [x0, x1) from the
// fractions 0.40810811, 0.99189189 (of the height), 0.03594771, 0.96405229 (of the width),
// truncated to integers like NumPy's astype(int32). 1242x375: rows 153..370, columns 44..1196.
struct CropRect {
  int y0 = 0, y1 = 0, x0 = 0, x1 = 0;
  bool contains(int x, int y) const { return y >= y0 && y < y1 && x >= x0 && x < x1; }
};
CropRect garg_crop(int width, int height);

class DepthAccumulator {
 public:
  explicit DepthAccumulator(DepthEvalOptions o = {});

  // pred, gt: row-major width*height depths in metres. A gt pixel is valid if it is finite
  // and within (min_depth, max_depth); region (optional, nonzero = include, e.g. obj_map > 0
  // for the foreground) narrows the scored pixels. The median-scaling ratio is computed on all
  // valid pixels of the image, not only the region: the scale belongs to the image, and a
  // region-only ratio would flatter small regions. Returns false (image not counted) if no
  // pixel is scored. A non-finite prediction at a scored pixel is an epc::Error (a broken
  // model must not look like a bad one); +inf and values <= 0 are clamped like any other.
  bool add(const float* pred, const float* gt, int width, int height, const uint8_t* region = nullptr);

  DepthMetrics result() const;
  const DepthEvalOptions& options() const { return options_; }
  // Median-scaling ratios of the counted images (empty without median scaling); monodepth2
  // reports their median and spread as a check of scale consistency.
  const std::vector<double>& scale_ratios() const { return ratios_; }

 private:
  DepthEvalOptions options_;
  std::array<double, 7> sums_{};  // per-image metrics summed over images, in DepthMetrics order
  size_t images_ = 0, pixels_ = 0;
  std::vector<double> ratios_;
};

// The "train-mean" baseline of depth tables: predict one depth everywhere, the mean of the
// valid ground truth (same validity rule as above, no crop) over the training set.
class MeanDepthBaseline {
 public:
  explicit MeanDepthBaseline(DepthEvalOptions o = {}) : options_(o) {}
  void add_training_gt(const float* gt, size_t count);
  size_t pixels() const { return pixels_; }
  double mean_depth() const;  // Error if no valid pixel was added
  // A width*height prediction filled with mean_depth(), to feed a DepthAccumulator.
  std::vector<float> prediction(int width, int height) const;

 private:
  DepthEvalOptions options_;
  double sum_ = 0;
  size_t pixels_ = 0;
};

// Median as NumPy's np.median: the mean of the two middle values for an even count. Reorders
// `values`. Error on an empty vector.
double median(std::vector<double>& values);

}  // namespace epc::eval
