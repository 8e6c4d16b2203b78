// Scene-flow outlier rates, segmentation metrics, the GMM and ATE on fixtures with known answers.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "engine/error.hpp"
#include "eval/error_maps.hpp"
#include "eval/flow_metrics.hpp"
#include "eval/pose_metrics.hpp"
#include "eval/seg_metrics.hpp"

namespace {

using namespace epc;
using namespace epc::eval;

data::ScalarMap scalar(int w, int h, float v) { return {w, h, std::vector<float>(size_t(w) * size_t(h), v)}; }
data::FlowMap flow(int w, int h, float u, float v) {
  const size_t n = size_t(w) * size_t(h);
  return {w, h, std::vector<float>(n, u), std::vector<float>(n, v), std::vector<uint8_t>(n, 1)};
}

TEST(OutlierRule, BothThresholdsMustBeExceeded) {
  EXPECT_FALSE(is_outlier(3.0, 10));    // exactly 3 px is not > 3
  EXPECT_TRUE(is_outlier(3.01, 10));    // > 3 px and > 0.5 px (5 % of 10)
  EXPECT_FALSE(is_outlier(4.0, 100));   // > 3 px but < 5 px (5 % of 100)
  EXPECT_TRUE(is_outlier(5.5, 100));
  EXPECT_TRUE(is_outlier(3.5, 0));      // zero ground-truth flow: only the 3 px rule binds
}

TEST(SceneFlow, KnownOutlierCountsPerRegion) {
  const int w = 10, h = 10;
  auto gt_d0 = scalar(w, h, 20), gt_d1 = scalar(w, h, 20), pred_d0 = gt_d0, pred_d1 = gt_d1;
  auto gt_f = flow(w, h, 100, 0), pred_f = gt_f;
  data::LabelMap obj{w, h, std::vector<uint16_t>(size_t(w) * size_t(h), 0)};
  for (size_t i = 0; i < 20; ++i) obj.labels[i] = 1;  // rows 0-1 foreground
  // D1: 5 outliers (+4 px on 20 px: > 3 px and > 1 px), 3 in fg; one pixel with +3.5 px on a
  // 100 px disparity passes only the absolute threshold and is not an outlier.
  for (size_t i : {0u, 5u, 10u, 50u, 60u}) pred_d0.values[i] += 4;
  gt_d0.values[70] = 100;
  pred_d0.values[70] = 103.5f;
  // Invalid ground truth is ignored, whatever the prediction.
  gt_d0.values[99] = 0;
  pred_d0.values[99] = 1000;
  // FL: 2 outliers (|err| = 6 > 3 and > 5 px = 5 % of 100), one pixel at 4 px error is not.
  pred_f.u[30] += 6;
  pred_f.v[31] += 6;
  pred_f.u[32] += 4;
  // D2: one outlier at pixel 30 too (same pixel as an FL outlier: SF counts it once).
  pred_d1.values[30] += 10;

  SceneFlowAccumulator acc;
  SceneFlowFrame f;
  f.gt_disp0 = &gt_d0;
  f.gt_disp1 = &gt_d1;
  f.gt_flow = &gt_f;
  f.obj_map = &obj;
  f.pred_disp0 = &pred_d0;
  f.pred_disp1 = &pred_d1;
  f.pred_flow = &pred_f;
  acc.add(f);
  const auto& m = acc.result();
  EXPECT_EQ(m.d1.all.pixels, 99u);
  EXPECT_EQ(m.d1.all.outliers, 5u);
  EXPECT_EQ(m.d1.fg.pixels, 20u);
  EXPECT_EQ(m.d1.fg.outliers, 3u);
  EXPECT_EQ(m.d1.bg.outliers, 2u);
  EXPECT_DOUBLE_EQ(m.d1.all.rate(), 5.0 / 99.0);
  EXPECT_EQ(m.fl.all.outliers, 2u);
  EXPECT_EQ(m.d2.all.outliers, 1u);
  EXPECT_EQ(m.sf.all.pixels, 99u);  // valid in all three
  EXPECT_EQ(m.sf.all.outliers, 5u + 2u - 0u);  // D1 {0,5,10,50,60} + FL {30,31}; D2's 30 already counted
  EXPECT_EQ(m.sf.fg.outliers, 3u);
}

TEST(SceneFlow, PerfectPredictionAndSizeMismatch) {
  auto gt = scalar(4, 3, 7), small = scalar(3, 3, 7);
  SceneFlowAccumulator acc;
  SceneFlowFrame f;
  f.gt_disp0 = &gt;
  f.pred_disp0 = &gt;
  acc.add(f);
  EXPECT_EQ(acc.result().d1.all.outliers, 0u);
  EXPECT_EQ(acc.result().d1.all.pixels, 12u);
  EXPECT_EQ(acc.result().d1.bg.pixels, 0u);  // no obj_map: no split
  f.pred_disp0 = &small;
  EXPECT_THROW(acc.add(f), Error);
}

TEST(SegMetrics, HandComputedConfusion) {
  // gt static: 70 predicted static, 10 moving; gt moving: 5 static, 15 moving.
  BinaryConfusion c;
  c.set(0, 0, 70);
  c.set(0, 1, 10);
  c.set(1, 0, 5);
  c.set(1, 1, 15);
  const auto m = seg_metrics(c);
  EXPECT_DOUBLE_EQ(m.pixel_acc, 85.0 / 100.0);
  EXPECT_DOUBLE_EQ(m.mean_acc, 0.5 * (70.0 / 80.0 + 15.0 / 20.0));
  const double iou0 = 70.0 / (80 + 75 - 70), iou1 = 15.0 / (20 + 25 - 15);
  EXPECT_DOUBLE_EQ(m.mean_iou, 0.5 * (iou0 + iou1));
  EXPECT_DOUBLE_EQ(m.fw_iou, (80 * iou0 + 20 * iou1) / 100.0);
}

TEST(SegMetrics, AccumulatesMasksAndIgnoresInvalid) {
  const uint8_t pred[] = {1, 1, 0, 0, 1}, gt[] = {1, 0, 0, 1, 1}, valid[] = {1, 1, 1, 1, 0};
  BinaryConfusion c;
  c.add(pred, gt, 5, valid);
  EXPECT_EQ(c.total(), 4u);
  EXPECT_EQ(c.count(1, 1), 1u);
  EXPECT_EQ(c.count(0, 1), 1u);
  EXPECT_EQ(c.count(1, 0), 1u);
  EXPECT_EQ(c.count(0, 0), 1u);
  BinaryConfusion perfect;
  perfect.add(gt, gt, 5);
  EXPECT_DOUBLE_EQ(seg_metrics(perfect).mean_iou, 1.0);
  // No moving pixel anywhere: the moving class is left out of the means (nanmean).
  const uint8_t zeros[] = {0, 0, 0};
  BinaryConfusion none;
  none.add(zeros, zeros, 3);
  EXPECT_DOUBLE_EQ(seg_metrics(none).mean_iou, 1.0);
  EXPECT_DOUBLE_EQ(seg_metrics(none).mean_acc, 1.0);
}

TEST(Gmm, SeparatesTwoClearModes) {
  // 900 static pixels near 0 (with a block of exact zeros), 100 moving near 2 m.
  std::vector<float> v;
  for (int i = 0; i < 900; ++i) v.push_back(i < 300 ? 0.0f : 0.01f * float(i % 7));
  for (int i = 0; i < 100; ++i) v.push_back(2.0f + 0.05f * float(i % 5 - 2));
  const auto g = fit_two_gaussians(v);
  ASSERT_FALSE(g.degenerate);
  EXPECT_TRUE(g.converged);
  EXPECT_NEAR(g.mean[1], 2.0, 0.05);
  EXPECT_NEAR(g.weight[1], 0.1, 0.01);
  const auto mask = gmm_moving_mask(v, g);
  for (size_t i = 0; i < v.size(); ++i) ASSERT_EQ(mask[i], i >= 900 ? 1 : 0) << i;
  // One value everywhere: nothing moves.
  const std::vector<float> flat(50, 0.3f);
  const auto gf = fit_two_gaussians(flat);
  EXPECT_TRUE(gf.degenerate);
  for (uint8_t m : gmm_moving_mask(flat, gf)) EXPECT_EQ(m, 0);
}

Eigen::Isometry3d pose(double yaw, double x, double y, double z) {
  return Eigen::Translation3d(x, y, z) * Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY());
}

TEST(Ate, ScaledCopyOfGroundTruthHasZeroError) {
  std::vector<Eigen::Isometry3d> gt, pred;
  for (int i = 0; i < 9; ++i) {
    const double yaw = 0.05 * i, x = 0.3 * std::sin(0.4 * i), z = 1.1 * i + 0.02 * i * i;
    gt.push_back(pose(yaw, x, 0.01 * i, z));
    pred.push_back(pose(yaw, 0.25 * x, 0.0025 * i, 0.25 * z));  // the same trajectory at 1/4 scale
  }
  const auto r = trajectory_ate(gt, pred);
  EXPECT_EQ(r.snippets, 5u);
  EXPECT_NEAR(r.mean, 0, 1e-12);
  // A trajectory in another world frame (rotated and shifted) is the same after re-expression.
  const Eigen::Isometry3d world = pose(0.7, 5, -1, 3);
  std::vector<Eigen::Isometry3d> moved;
  for (const auto& p : pred) {
    const auto inv_world_p = relative_pose(world, p);  // world^-1 p: a rigid change of world frame
    moved.push_back(inv_world_p);
  }
  EXPECT_NEAR(trajectory_ate(gt, moved).mean, 0, 1e-12);
}

TEST(Ate, SfmLearnerFormula) {
  // Ground truth straight along z by 1 m per frame; prediction with a sideways offset at the
  // last frame only. Optimal scale, then sqrt(sum |e|^2) / N.
  std::vector<Eigen::Isometry3d> gt, pred;
  for (int i = 0; i < 5; ++i) {
    gt.push_back(pose(0, 0, 0, i));
    pred.push_back(pose(0, i == 4 ? 1.0 : 0.0, 0, i));
  }
  // scale = sum(g.p) / sum(p.p) = 30 / 31; error^2 = sum |s p - g|^2.
  const double s = 30.0 / 31.0;
  double sq = 0;
  for (int i = 0; i < 5; ++i) {
    const double ex = s * (i == 4 ? 1.0 : 0.0), ez = s * i - i;
    sq += ex * ex + ez * ez;
  }
  EXPECT_NEAR(snippet_ate(gt, pred), std::sqrt(sq) / 5.0, 1e-12);
  EXPECT_THROW(trajectory_ate(gt, {pred.begin(), pred.begin() + 4}), Error);
}

TEST(ErrorMaps, LogColourBins) {
  EXPECT_EQ(log_error_colour(0.0), (std::array<uint8_t, 3>{49, 54, 149}));
  EXPECT_EQ(log_error_colour(0.99), (std::array<uint8_t, 3>{224, 243, 248}));
  EXPECT_EQ(log_error_colour(1.0), (std::array<uint8_t, 3>{254, 224, 144}));  // the outlier boundary
  EXPECT_EQ(log_error_colour(1e12), (std::array<uint8_t, 3>{165, 0, 38}));
  // Disparity: exact pixel dark blue, outlier red-ish, invalid black, occluded-only halved.
  auto gt = scalar(3, 1, 20), noc = gt, pred = gt;
  gt.values[2] = 0;
  noc.values[1] = 0;
  pred.values[1] = 100;  // err 80: min(80 / 3, 20 * 80 / 20) = 26.7 -> last bin, halved
  const auto im = disparity_error_image(pred, gt, &noc);
  EXPECT_EQ(im.rgb[0], 49);
  EXPECT_EQ(im.rgb[3], 165 / 2);
  EXPECT_EQ(im.rgb[6], 0);
}

}  // namespace
