#include "eval/seg_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace epc::eval {

void BinaryConfusion::add(const uint8_t* pred, const uint8_t* gt, size_t count, const uint8_t* valid) {
  for (size_t i = 0; i < count; ++i) {
    if (valid && !valid[i]) continue;
    ++n_[gt[i] ? 1 : 0][pred[i] ? 1 : 0];
  }
}

SegMetrics seg_metrics(const BinaryConfusion& c) {
  SegMetrics m;
  m.pixels = c.total();
  if (m.pixels == 0) return m;
  double correct = 0, acc_sum = 0, iou_sum = 0, fw_sum = 0;
  int acc_classes = 0, iou_classes = 0;
  for (int i = 0; i < 2; ++i) {
    const double nii = double(c.count(i, i));
    const double ti = double(c.count(i, 0) + c.count(i, 1));      // ground truth of class i
    const double pi = double(c.count(0, i) + c.count(1, i));      // predicted as class i
    correct += nii;
    if (ti > 0) {
      acc_sum += nii / ti;
      ++acc_classes;
    }
    const double uni = ti + pi - nii;
    if (uni > 0) {
      iou_sum += nii / uni;
      fw_sum += ti * nii / uni;
      ++iou_classes;
    }
  }
  const double total = double(m.pixels);
  m.pixel_acc = correct / total;
  m.mean_acc = acc_classes ? acc_sum / acc_classes : 0;
  m.mean_iou = iou_classes ? iou_sum / iou_classes : 0;
  m.fw_iou = fw_sum / total;
  return m;
}

std::vector<uint8_t> threshold_mask(const std::vector<float>& values, float threshold) {
  std::vector<uint8_t> mask(values.size());
  for (size_t i = 0; i < values.size(); ++i) mask[i] = values[i] > threshold ? 1 : 0;
  return mask;
}

namespace {

double percentile(std::vector<float> v, double q) {
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * double(v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

// log N(x; mean, var) + log weight.
double log_weighted_density(double x, double weight, double mean, double var) {
  constexpr double kLog2Pi = 1.8378770664093453;
  const double d = x - mean;
  return std::log(weight) - 0.5 * (kLog2Pi + std::log(var) + d * d / var);
}

}  // namespace

TwoGaussians fit_two_gaussians(const std::vector<float>& values, int max_iterations, double tolerance) {
  TwoGaussians g;
  const size_t n = values.size();
  if (n < 2) {
    g.degenerate = true;
    return g;
  }
  double mean = 0;
  for (float v : values) mean += v;
  mean /= double(n);
  double var = 0;
  for (float v : values) var += (v - mean) * (v - mean);
  var /= double(n);
  const double scale = std::max(std::abs(mean), 1.0);
  if (var <= 1e-12 * scale * scale) {
    g.degenerate = true;
    return g;
  }
  const double floor = std::max(1e-6 * var, 1e-12);
  g.weight = {0.5, 0.5};
  g.mean = {percentile(values, 0.1), percentile(values, 0.9)};
  if (g.mean[1] <= g.mean[0]) g.mean = {mean - std::sqrt(var), mean + std::sqrt(var)};
  g.variance = {var, var};

  std::vector<double> r1(n);  // responsibility of component 1
  double previous = -std::numeric_limits<double>::infinity();
  for (g.iterations = 1; g.iterations <= max_iterations; ++g.iterations) {
    // E step, in the log domain (log-sum-exp), accumulating the log-likelihood.
    double loglik = 0;
    for (size_t i = 0; i < n; ++i) {
      const double l0 = log_weighted_density(values[i], g.weight[0], g.mean[0], g.variance[0]);
      const double l1 = log_weighted_density(values[i], g.weight[1], g.mean[1], g.variance[1]);
      const double top = std::max(l0, l1);
      const double lse = top + std::log(std::exp(l0 - top) + std::exp(l1 - top));
      r1[i] = std::exp(l1 - lse);
      loglik += lse;
    }
    // M step.
    double n1 = 0, s1 = 0, s0 = 0;
    for (size_t i = 0; i < n; ++i) {
      n1 += r1[i];
      s1 += r1[i] * values[i];
      s0 += (1 - r1[i]) * values[i];
    }
    const double n0 = double(n) - n1;
    if (n0 < 1e-9 || n1 < 1e-9) {  // one component took everything: a single mode
      g.degenerate = true;
      break;
    }
    g.mean = {s0 / n0, s1 / n1};
    double v0 = 0, v1 = 0;
    for (size_t i = 0; i < n; ++i) {
      const double d0 = values[i] - g.mean[0], d1 = values[i] - g.mean[1];
      v0 += (1 - r1[i]) * d0 * d0;
      v1 += r1[i] * d1 * d1;
    }
    g.variance = {std::max(v0 / n0, floor), std::max(v1 / n1, floor)};
    g.weight = {n0 / double(n), n1 / double(n)};
    if (std::abs(loglik - previous) <= tolerance * std::abs(loglik)) {
      g.converged = true;
      break;
    }
    previous = loglik;
  }
  g.iterations = std::min(g.iterations, max_iterations);
  if (g.mean[0] > g.mean[1]) {
    std::swap(g.weight[0], g.weight[1]);
    std::swap(g.mean[0], g.mean[1]);
    std::swap(g.variance[0], g.variance[1]);
  }
  return g;
}

std::vector<uint8_t> gmm_moving_mask(const std::vector<float>& values, const TwoGaussians& g) {
  std::vector<uint8_t> mask(values.size(), 0);
  if (g.degenerate) return mask;
  for (size_t i = 0; i < values.size(); ++i) {
    const double l0 = log_weighted_density(values[i], g.weight[0], g.mean[0], g.variance[0]);
    const double l1 = log_weighted_density(values[i], g.weight[1], g.mean[1], g.variance[1]);
    // A narrow static component can lose to the broad moving one far *below* its mean too;
    // values under the static mean are never moving.
    mask[i] = (l1 > l0 && values[i] > g.mean[0]) ? 1 : 0;
  }
  return mask;
}

}  // namespace epc::eval
