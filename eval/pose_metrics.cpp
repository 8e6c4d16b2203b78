#include "eval/pose_metrics.hpp"

#include <cmath>
#include <string>

#include "engine/error.hpp"

namespace epc::eval {

Eigen::Isometry3d relative_pose(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  // t_b - t_a first, as always (a.inverse() * b rounds otherwise); R_a^T times a matrix or a
  // vector sums over k in order, so the reported digits stay what they were.
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = a.linear().transpose() * b.linear();
  out.translation() = a.linear().transpose() * (b.translation() - a.translation());
  return out;
}

double snippet_ate(const std::vector<Eigen::Isometry3d>& gt, const std::vector<Eigen::Isometry3d>& pred) {
  if (gt.size() != pred.size() || gt.size() < 2)
    throw Error("ATE: a snippet needs the same number (>= 2) of ground-truth and predicted poses, got " +
                std::to_string(gt.size()) + " and " + std::to_string(pred.size()));
  const size_t n = gt.size();
  std::vector<Eigen::Vector3d> g(n), p(n);
  for (size_t i = 0; i < n; ++i) {
    g[i] = relative_pose(gt[0], gt[i]).translation();
    p[i] = relative_pose(pred[0], pred[i]).translation();
  }
  // Shift so that the first positions coincide (both are the origin after re-expression; kept
  // for exactness with SfMLearner), then the optimal scale.
  double dot = 0, norm = 0;
  for (size_t i = 0; i < n; ++i)
    for (size_t k = 0; k < 3; ++k) {
      p[i][k] += g[0][k] - p[0][k];
      dot += g[i][k] * p[i][k];
      norm += p[i][k] * p[i][k];
    }
  const double scale = norm > 0 ? dot / norm : 0.0;
  double sq = 0;
  for (size_t i = 0; i < n; ++i)
    for (size_t k = 0; k < 3; ++k) {
      const double e = scale * p[i][k] - g[i][k];
      sq += e * e;
    }
  return std::sqrt(sq) / double(n);
}

AteResult trajectory_ate(const std::vector<Eigen::Isometry3d>& gt, const std::vector<Eigen::Isometry3d>& pred,
                         size_t snippet_length) {
  if (gt.size() != pred.size())
    throw Error("ATE: " + std::to_string(gt.size()) + " ground-truth poses but " + std::to_string(pred.size()) +
                " predicted ones");
  if (snippet_length < 2 || gt.size() < snippet_length)
    throw Error("ATE: " + std::to_string(gt.size()) + " poses, fewer than one snippet of " +
                std::to_string(snippet_length));
  AteResult r;
  for (size_t start = 0; start + snippet_length <= gt.size(); ++start) {
    const auto first = static_cast<std::ptrdiff_t>(start), last = static_cast<std::ptrdiff_t>(start + snippet_length);
    r.per_snippet.push_back(snippet_ate({gt.begin() + first, gt.begin() + last}, {pred.begin() + first, pred.begin() + last}));
  }
  r.snippets = r.per_snippet.size();
  for (double e : r.per_snippet) r.mean += e;
  r.mean /= double(r.snippets);
  for (double e : r.per_snippet) r.stddev += (e - r.mean) * (e - r.mean);
  r.stddev = std::sqrt(r.stddev / double(r.snippets));
  return r;
}

}  // namespace epc::eval
