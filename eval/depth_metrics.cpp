#include "eval/depth_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "engine/error.hpp"

namespace epc::eval {

CropRect garg_crop(int width, int height) {
  // The fractions of monodepth2's evaluate_depth.py; static_cast truncates toward zero as
  // NumPy's astype(np.int32) does for these positive values.
  CropRect r;
  r.y0 = static_cast<int>(0.40810811 * height);
  r.y1 = static_cast<int>(0.99189189 * height);
  r.x0 = static_cast<int>(0.03594771 * width);
  r.x1 = static_cast<int>(0.96405229 * width);
  return r;
}

double median(std::vector<double>& values) {
  if (values.empty()) throw Error("median of an empty set");
  const size_t n = values.size(), mid = n / 2;
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(mid), values.end());
  const double upper = values[mid];
  if (n % 2 == 1) return upper;
  const double lower = *std::max_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(mid));
  return 0.5 * (lower + upper);
}

namespace {

bool valid_gt(float g, const DepthEvalOptions& o) { return std::isfinite(g) && g > o.min_depth && g < o.max_depth; }

}  // namespace

DepthAccumulator::DepthAccumulator(DepthEvalOptions o) : options_(o) {
  if (!(o.min_depth > 0) || !(o.max_depth > o.min_depth))
    throw Error("depth evaluation: need 0 < min_depth < max_depth, got " + std::to_string(o.min_depth) + " and " +
                std::to_string(o.max_depth));
}

bool DepthAccumulator::add(const float* pred, const float* gt, int width, int height, const uint8_t* region) {
  if (width <= 0 || height <= 0) return false;
  const CropRect crop = options_.garg_crop ? garg_crop(width, height) : CropRect{0, height, 0, width};
  const auto w = static_cast<size_t>(width);

  // Pixels the image's metrics use, and (for the scale) all valid pixels of the image.
  std::vector<size_t> scored;
  std::vector<double> gt_valid, pred_valid;
  for (int y = crop.y0; y < crop.y1; ++y) {
    for (int x = crop.x0; x < crop.x1; ++x) {
      const size_t i = static_cast<size_t>(y) * w + static_cast<size_t>(x);
      if (!valid_gt(gt[i], options_)) continue;
      if (options_.median_scaling) {
        gt_valid.push_back(gt[i]);
        pred_valid.push_back(pred[i]);
      }
      if (region && !region[i]) continue;
      if (std::isnan(pred[i]))
        throw Error("depth evaluation: predicted depth is NaN at pixel (" + std::to_string(x) + ", " +
                    std::to_string(y) + ")");
      scored.push_back(i);
    }
  }
  if (scored.empty()) return false;

  double scale = 1.0;
  if (options_.median_scaling) {
    const double median_pred = median(pred_valid);
    if (!(median_pred > 0) || !std::isfinite(median_pred))
      throw Error("depth evaluation: median scaling needs a positive finite median prediction, got " +
                  std::to_string(median_pred));
    scale = median(gt_valid) / median_pred;
    ratios_.push_back(scale);
  }

  std::array<double, 7> s{};  // abs_rel, sq_rel, squared error, squared log error, a1, a2, a3
  for (const size_t i : scored) {
    const double g = gt[i];
    const double p = std::clamp(double(pred[i]) * scale, double(options_.min_depth), double(options_.max_depth));
    const double d = g - p, dl = std::log(g) - std::log(p), ratio = std::max(g / p, p / g);
    s[0] += std::abs(d) / g;
    s[1] += d * d / g;
    s[2] += d * d;
    s[3] += dl * dl;
    s[4] += ratio < 1.25 ? 1 : 0;
    s[5] += ratio < 1.25 * 1.25 ? 1 : 0;
    s[6] += ratio < 1.25 * 1.25 * 1.25 ? 1 : 0;
  }
  const double n = static_cast<double>(scored.size());
  for (double& v : s) v /= n;
  s[2] = std::sqrt(s[2]);
  s[3] = std::sqrt(s[3]);
  for (size_t k = 0; k < s.size(); ++k) sums_[k] += s[k];
  ++images_;
  pixels_ += scored.size();
  return true;
}

DepthMetrics DepthAccumulator::result() const {
  DepthMetrics m;
  m.images = images_;
  m.pixels = pixels_;
  if (images_ == 0) return m;
  const double n = static_cast<double>(images_);
  m.abs_rel = sums_[0] / n;
  m.sq_rel = sums_[1] / n;
  m.rmse = sums_[2] / n;
  m.rmse_log = sums_[3] / n;
  m.a1 = sums_[4] / n;
  m.a2 = sums_[5] / n;
  m.a3 = sums_[6] / n;
  return m;
}

void MeanDepthBaseline::add_training_gt(const float* gt, size_t count) {
  for (size_t i = 0; i < count; ++i) {
    if (!valid_gt(gt[i], options_)) continue;
    sum_ += gt[i];
    ++pixels_;
  }
}

double MeanDepthBaseline::mean_depth() const {
  if (pixels_ == 0) throw Error("train-mean baseline: no valid ground-truth depth was added");
  return sum_ / static_cast<double>(pixels_);
}

std::vector<float> MeanDepthBaseline::prediction(int width, int height) const {
  return std::vector<float>(static_cast<size_t>(std::max(0, width)) * static_cast<size_t>(std::max(0, height)),
                            static_cast<float>(mean_depth()));
}

}  // namespace epc::eval
