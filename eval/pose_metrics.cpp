#include "eval/pose_metrics.hpp"

#include <array>
#include <cmath>
#include <string>

#include "engine/error.hpp"

namespace epc::eval {

data::Pose34 relative_pose(const data::Pose34& a, const data::Pose34& b) {
  // a^-1 = [R^T | -R^T t]; a^-1 b = [R^T Rb | R^T (tb - t)].
  data::Pose34 out{};
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) {
      double v = 0;
      for (int k = 0; k < 3; ++k) {
        const double rt = a[size_t(k * 4 + r)];  // (R^T)[r][k]
        const double bv = c < 3 ? b[size_t(k * 4 + c)] : b[size_t(k * 4 + 3)] - a[size_t(k * 4 + 3)];
        v += rt * bv;
      }
      out[size_t(r * 4 + c)] = v;
    }
  }
  return out;
}

double snippet_ate(const std::vector<data::Pose34>& gt, const std::vector<data::Pose34>& pred) {
  if (gt.size() != pred.size() || gt.size() < 2)
    throw Error("ATE: a snippet needs the same number (>= 2) of ground-truth and predicted poses, got " +
                std::to_string(gt.size()) + " and " + std::to_string(pred.size()));
  const size_t n = gt.size();
  std::vector<std::array<double, 3>> g(n), p(n);
  for (size_t i = 0; i < n; ++i) {
    const auto rg = relative_pose(gt[0], gt[i]), rp = relative_pose(pred[0], pred[i]);
    g[i] = {rg[3], rg[7], rg[11]};
    p[i] = {rp[3], rp[7], rp[11]};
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

AteResult trajectory_ate(const std::vector<data::Pose34>& gt, const std::vector<data::Pose34>& pred,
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
