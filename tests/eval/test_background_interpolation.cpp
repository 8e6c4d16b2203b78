// The KITTI devkit's background interpolation of invalid predicted pixels, and the scene-flow
// scores of a sparse prediction with and without it (the 5x4 sparse case of eval_fixtures.hpp,
// every number below worked out by hand). Outlier: error > 3 px and > 5 % of the gt magnitude.
#include <gtest/gtest.h>

#include <vector>

#include "eval/flow_metrics.hpp"
#include "eval/protocols.hpp"
#include "tests/eval/eval_fixtures.hpp"

namespace {

using namespace epc;
using namespace epc::eval;
using namespace epc::eval::test;

TEST(InterpolateBackground, DisparityGapsTakeTheSmallerNeighbourThenEdgesAndColumnsAreExtended) {
  SparseCase c = sparse_case();
  interpolate_background(c.pred_d0);
  // Row 0 [0 20 0 0 30]: the gap between 20 and 30 takes 20 (the smaller, background), the
  // leading pixel the first valid 20. Row 1 has no valid pixel and lies between valid rows:
  // it stays invalid, -1 as the devkit stores it. Row 2 [10 0 40 0 0]: gap -> min(10, 40) = 10,
  // the trailing two -> 40. Row 3 (all invalid, below the last valid row): a copy of row 2.
  EXPECT_EQ(c.pred_d0.values, (std::vector<float>{20, 20, 20, 20, 30,  //
                                                  -1, -1, -1, -1, -1,  //
                                                  10, 10, 40, 40, 40,  //
                                                  10, 10, 40, 40, 40}));
  interpolate_background(c.pred_d1);
  // Row 1 [0 0 8 0 0] -> all 8; row 0 (above the first valid row) copies it; row 2
  // [50 0 0 0 20]: gap -> min(50, 20) = 20; row 3 is dense and unchanged.
  EXPECT_EQ(c.pred_d1.values, (std::vector<float>{8, 8, 8, 8, 8,  //
                                                  8, 8, 8, 8, 8,  //
                                                  50, 20, 20, 20, 20,  //
                                                  50, 20, 20, 20, 20}));
  data::ScalarMap none{3, 2, std::vector<float>(6, 0.0f)};
  interpolate_background(none);
  EXPECT_EQ(none.values, std::vector<float>(6, -1.0f));
}

TEST(InterpolateBackground, FlowTakesTheSmallerUAndVSeparately) {
  SparseCase c = sparse_case();
  interpolate_background(c.pred_flow);
  // Row 0: gap between (5, 1) and (1, 5) -> (min(5, 1), min(1, 5)) = (1, 1), trailing -> (1, 5).
  // Row 1: no valid pixel, between valid rows: stays invalid with (0, 0).
  // Row 2 [- (-4,2) - - (6,-3)]: leading -> (-4, 2), gap -> (min(-4, 6), min(2, -3)) = (-4, -3).
  // Row 3: a copy of row 2.
  const std::vector<float> u{5, 1, 1, 1, 1, 0, 0, 0, 0, 0, -4, -4, -4, -4, 6, -4, -4, -4, -4, 6};
  const std::vector<float> v{1, 1, 1, 5, 5, 0, 0, 0, 0, 0, 2, 2, -3, -3, -3, 2, 2, -3, -3, -3};
  const std::vector<uint8_t> valid{1, 1, 1, 1, 1, 0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1};
  EXPECT_EQ(c.pred_flow.u, u);
  EXPECT_EQ(c.pred_flow.v, v);
  EXPECT_EQ(c.pred_flow.valid, valid);
}

// Scores of the sparse case, stored (no interpolation) and interpolated; counts as
// (outliers, pixels). Per row, with the filled maps of the tests above:
//  D1 (18 valid gt pixels):
//   stored:  row 0 pred 0 at u=0,2,3 vs 20 -> 3; row 1 pred 0 vs [2.5 2.5 10 10]: 2.5 px is
//            not > 3, 10 px is -> 2; row 2 [10 0 40 0 0] vs [10 12 40 40 40] -> 3; row 3 all
//            0 vs [10 30 40 40] -> 4. Total 12; foreground (row 0) 3 of 5.
//   filled:  row 0 exact -> 0; row 1 -1 vs [2.5 2.5 10 10]: 3.5 px > 3 and > 0.125 -> 4;
//            row 2 [10 10 40 40 40]: 2 px at u=1 -> 0; row 3 the same vs [10 30 40 40]: 20 px
//            at u=1 -> 1. Total 5; foreground 0 of 5.
//  D2 (19 valid): stored: row 0 all 0 vs 8 -> 5; row 1 [0 0 8 0 0] -> 4; row 2 [50 0 0 0 20]
//   vs [50 50 20 20 20] -> 3; row 3 exact -> 0: 12. Filled: only row 2 u=1 (20 vs 50) -> 1.
//  FL (17 valid): stored (invalid = (0, 0)): row 0 u=4 |(1,5)| = 5.1 -> 1 (u=1,2: 1.41, no);
//   row 1 (2,2): 2.83 no, (10,0): yes -> 1; row 2 u=0 4.47, u=2 4.47, u=3 5 -> 3; row 3 all
//   5 -> 5: 10. Filled: row 1 (still (0, 0)) -> 1; row 2 u=2 (-4,-3) vs (-4,2): 5 px -> 1: 2.
//  SF (16 pixels valid in all three: not (1,2), (1,3), (1,4), (3,4)): stored: row 0 (D2) 5,
//   row 1 (D2) 2, row 2 (D1 u=1,3,4, D2 u=1,2,3, FL u=0,2,3) 5, row 3 (D1) 4: 16. Filled:
//   D1 (1,0), (1,1), (3,1), D2 (2,1), FL (1,1), (2,2): 5.
struct Expected {
  size_t d1, d1_fg, d2, fl, fl_fg, sf;
};
constexpr Expected kStored{12, 3, 12, 10, 1, 16}, kFilled{5, 0, 1, 2, 0, 5};

void expect_scores(const SceneFlowMetrics& m, const Expected& e) {
  EXPECT_EQ(m.d1.all.outliers, e.d1);
  EXPECT_EQ(m.d1.all.pixels, 18u);
  EXPECT_EQ(m.d1.fg.outliers, e.d1_fg);
  EXPECT_EQ(m.d1.fg.pixels, 5u);
  EXPECT_EQ(m.d1.bg.outliers, e.d1 - e.d1_fg);
  EXPECT_EQ(m.d2.all.outliers, e.d2);
  EXPECT_EQ(m.d2.all.pixels, 19u);
  EXPECT_EQ(m.fl.all.outliers, e.fl);
  EXPECT_EQ(m.fl.all.pixels, 17u);
  EXPECT_EQ(m.fl.fg.outliers, e.fl_fg);
  EXPECT_EQ(m.sf.all.outliers, e.sf);
  EXPECT_EQ(m.sf.all.pixels, 16u);
}

SceneFlowMetrics score(const SparseCase& c) {
  SceneFlowFrame f;
  f.gt_disp0 = &c.gt_d0;
  f.gt_disp1 = &c.gt_d1;
  f.gt_flow = &c.gt_flow;
  f.obj_map = &c.obj_map;
  f.pred_disp0 = &c.pred_d0;
  f.pred_disp1 = &c.pred_d1;
  f.pred_flow = &c.pred_flow;
  SceneFlowAccumulator acc;
  acc.add(f);
  return acc.result();
}

TEST(InterpolateBackground, SparseScoresStoredAndFilled) {
  SparseCase c = sparse_case();
  expect_scores(score(c), kStored);
  interpolate_background(c.pred_d0);
  interpolate_background(c.pred_d1);
  interpolate_background(c.pred_flow);
  expect_scores(score(c), kFilled);
}

TEST(InterpolateBackground, SceneFlowProtocolFillsByDefaultAndNotOnRequest) {
  TempDir dir;
  write_sparse_case(dir.path);
  SceneFlowProtocolOptions o;
  o.gt = dir.path / "gt";
  o.pred = dir.path / "pred";
  const auto filled = evaluate_scene_flow(o);
  EXPECT_TRUE(filled.interpolate_background);
  expect_scores(filled.metrics, kFilled);
  o.interpolate_background = false;
  const auto stored = evaluate_scene_flow(o);
  EXPECT_FALSE(stored.interpolate_background);
  expect_scores(stored.metrics, kStored);
}

}  // namespace
