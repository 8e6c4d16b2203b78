// Depth metrics on fixtures whose answers are known in closed form.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "engine/error.hpp"
#include "eval/depth_metrics.hpp"

namespace {

using epc::eval::DepthAccumulator;
using epc::eval::DepthEvalOptions;

std::vector<float> ramp(int w, int h, float lo, float hi) {
  std::vector<float> d(size_t(w) * size_t(h));
  for (size_t i = 0; i < d.size(); ++i) d[i] = lo + (hi - lo) * float(i) / float(d.size() - 1);
  return d;
}

TEST(DepthMetrics, PerfectPredictionHasZeroError) {
  const auto gt = ramp(16, 8, 2.0f, 70.0f);
  DepthAccumulator acc;
  ASSERT_TRUE(acc.add(gt.data(), gt.data(), 16, 8));
  const auto m = acc.result();
  EXPECT_EQ(m.images, 1u);
  EXPECT_EQ(m.pixels, 128u);
  EXPECT_DOUBLE_EQ(m.abs_rel, 0);
  EXPECT_DOUBLE_EQ(m.sq_rel, 0);
  EXPECT_DOUBLE_EQ(m.rmse, 0);
  EXPECT_DOUBLE_EQ(m.rmse_log, 0);
  EXPECT_DOUBLE_EQ(m.a1, 1);
  EXPECT_DOUBLE_EQ(m.a3, 1);
}

TEST(DepthMetrics, ScaledPredictionGivesAnalyticErrorsAndMedianScalingUndoesThem) {
  const int w = 10, h = 10;
  const auto gt = ramp(w, h, 5.0f, 50.0f);  // all well inside (1e-3, 80) after scaling by 1.5
  std::vector<float> pred(gt.size());
  const double k = 1.5;
  for (size_t i = 0; i < gt.size(); ++i) pred[i] = float(gt[i] * k);
  DepthAccumulator plain;
  plain.add(pred.data(), gt.data(), w, h);
  const auto m = plain.result();
  // |g - k g| / g = k - 1; log error = log k; ratio k = 1.5 > 1.25 but < 1.5625.
  EXPECT_NEAR(m.abs_rel, k - 1, 1e-6);
  EXPECT_NEAR(m.rmse_log, std::log(k), 1e-6);
  double sq_rel = 0, se = 0;
  for (float g : gt) {
    sq_rel += (k - 1) * (k - 1) * g;
    se += (k - 1) * (k - 1) * double(g) * g;
  }
  EXPECT_NEAR(m.sq_rel, sq_rel / double(gt.size()), 1e-4);
  EXPECT_NEAR(m.rmse, std::sqrt(se / double(gt.size())), 1e-4);
  EXPECT_DOUBLE_EQ(m.a1, 0);
  EXPECT_DOUBLE_EQ(m.a2, 1);

  DepthAccumulator scaled(DepthEvalOptions{.median_scaling = true});
  scaled.add(pred.data(), gt.data(), w, h);
  EXPECT_NEAR(scaled.result().abs_rel, 0, 1e-6);
  EXPECT_DOUBLE_EQ(scaled.result().a1, 1);
  ASSERT_EQ(scaled.scale_ratios().size(), 1u);
  EXPECT_NEAR(scaled.scale_ratios()[0], 1 / k, 1e-6);
}

TEST(DepthMetrics, AveragesPerImageNotPerPixel) {
  // Image A: 1 scored pixel with abs_rel 1; image B: 4 pixels with abs_rel 0.
  // Per image: (1 + 0) / 2 = 0.5 (per pixel it would be 0.2).
  const float gt_a[] = {10, 0, 0, 0}, pred_a[] = {20, 1, 1, 1};
  const float gt_b[] = {10, 10, 10, 10}, pred_b[] = {10, 10, 10, 10};
  DepthAccumulator acc;
  acc.add(pred_a, gt_a, 2, 2);
  acc.add(pred_b, gt_b, 2, 2);
  EXPECT_EQ(acc.result().images, 2u);
  EXPECT_EQ(acc.result().pixels, 5u);
  EXPECT_DOUBLE_EQ(acc.result().abs_rel, 0.5);
}

TEST(DepthMetrics, InvalidGroundTruthIsIgnoredAndPredictionsClamped) {
  const float nan = std::nanf("");
  // gt: 0 (invalid), NaN, 90 (beyond the cap), -1, one valid pixel at 10.
  const float gt[] = {0, nan, 90, -1, 10, 0};
  const float pred[] = {1000, 3, 3, 3, 200, 3};  // 200 clamps to 80 -> abs_rel 7
  DepthAccumulator acc;
  ASSERT_TRUE(acc.add(pred, gt, 3, 2));
  EXPECT_EQ(acc.result().pixels, 1u);
  EXPECT_NEAR(acc.result().abs_rel, 7.0, 1e-9);
  const float none[] = {0, 0, 0, 0, 0, 0};
  EXPECT_FALSE(acc.add(pred, none, 3, 2));
  EXPECT_EQ(acc.result().images, 1u);
}

TEST(DepthMetrics, RegionSelectsPixelsButScaleComesFromTheWholeImage) {
  // Background (region 0) predicted exactly, foreground 2x too far.
  const float gt[] = {10, 10, 10, 10, 10, 20};
  const float pred[] = {10, 10, 10, 10, 10, 40};
  const uint8_t fg[] = {0, 0, 0, 0, 0, 1};
  uint8_t bg[6];
  for (int i = 0; i < 6; ++i) bg[i] = uint8_t(!fg[i]);
  DepthAccumulator acc_fg, acc_bg;
  acc_fg.add(pred, gt, 3, 2, fg);
  acc_bg.add(pred, gt, 3, 2, bg);
  EXPECT_EQ(acc_fg.result().pixels, 1u);
  EXPECT_DOUBLE_EQ(acc_fg.result().abs_rel, 1.0);
  EXPECT_DOUBLE_EQ(acc_bg.result().abs_rel, 0.0);
  // Median scaling: ratio from all 6 pixels is 1 (median 10 / 10), so fg keeps its error.
  DepthAccumulator med_fg(DepthEvalOptions{.median_scaling = true});
  med_fg.add(pred, gt, 3, 2, fg);
  EXPECT_DOUBLE_EQ(med_fg.result().abs_rel, 1.0);
}

TEST(DepthMetrics, NanPredictionIsAnError) {
  const float gt[] = {10, 10};
  const float pred[] = {10, std::nanf("")};
  DepthAccumulator acc;
  EXPECT_THROW(acc.add(pred, gt, 2, 1), epc::Error);
}

TEST(DepthMetrics, GargCropIsExact) {
  const auto c = epc::eval::garg_crop(1242, 375);
  EXPECT_EQ(c.y0, 153);
  EXPECT_EQ(c.y1, 371);
  EXPECT_EQ(c.x0, 44);
  EXPECT_EQ(c.x1, 1197);
  // Only pixels inside the crop count: a wrong prediction outside changes nothing.
  const int w = 1242, h = 375;
  std::vector<float> gt(size_t(w) * h, 20.0f), pred(gt);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (!c.contains(x, y)) pred[size_t(y) * w + size_t(x)] = 60.0f;
  DepthAccumulator acc(DepthEvalOptions{.garg_crop = true});
  acc.add(pred.data(), gt.data(), w, h);
  EXPECT_EQ(acc.result().pixels, size_t(371 - 153) * size_t(1197 - 44));
  EXPECT_DOUBLE_EQ(acc.result().abs_rel, 0.0);
  // One wrong pixel on the crop's inner border corner counts; one just outside does not.
  pred[size_t(153) * w + 44] = 40.0f;
  pred[size_t(370) * w + 1196] = 40.0f;
  DepthAccumulator border(DepthEvalOptions{.garg_crop = true});
  border.add(pred.data(), gt.data(), w, h);
  EXPECT_NEAR(border.result().abs_rel, 2.0 / double(border.result().pixels), 1e-12);
}

TEST(DepthMetrics, MedianMatchesNumpy) {
  std::vector<double> odd{3, 1, 2}, even{4, 1, 3, 2};
  EXPECT_DOUBLE_EQ(epc::eval::median(odd), 2);
  EXPECT_DOUBLE_EQ(epc::eval::median(even), 2.5);
}

TEST(DepthMetrics, TrainMeanBaseline) {
  epc::eval::MeanDepthBaseline base;
  const float a[] = {10, 0, 30};  // 0 invalid
  const float b[] = {20, 100};    // 100 beyond the cap
  base.add_training_gt(a, 3);
  base.add_training_gt(b, 2);
  EXPECT_EQ(base.pixels(), 3u);
  EXPECT_DOUBLE_EQ(base.mean_depth(), 20.0);
  const auto p = base.prediction(2, 1);
  ASSERT_EQ(p.size(), 2u);
  EXPECT_FLOAT_EQ(p[1], 20.0f);
  epc::eval::MeanDepthBaseline empty;
  EXPECT_THROW(empty.mean_depth(), epc::Error);
}

}  // namespace
