#pragma once
// KITTI 2015 scene-flow outlier rates, as the devkit's evaluate_scene_flow.cpp counts them:
// a pixel with valid ground truth is an outlier when its end-point error is > 3 px AND > 5 %
// of the ground-truth magnitude (|d| for disparities, |(u, v)| for flow). Rates are outliers
// over valid pixels accumulated over all pixels of all images (not averaged per image), split
// into background (obj_map == 0), foreground (obj_map > 0) and all.
//   D1: disparity of frame t           vs disp_occ_0
//   D2: disparity of frame t+1 mapped into frame t (sampled at p + F(p)) vs disp_occ_1
//   FL: optical flow t -> t+1          vs flow_occ
//   SF: outlier in D1, D2 or FL, on the pixels valid in all three ground truths
// Invalid predicted pixels (disparity 0, flow not valid): the devkit fills them first with
// interpolate_background below; the protocol does the same by default (SceneFlowProtocolOptions::
// interpolate_background), or scores them with their stored value (0). epc-infer writes dense
// maps, for which both give the same numbers.
#include <cstddef>

#include "data/kitti_io.hpp"

namespace epc::eval {

// The KITTI 2015 devkit's interpolateBackground (io_disp.h, io_flow.h), in place:
//  1. each row: a run of invalid pixels between two valid ones takes the smaller of the two
//     values (for flow, u and v each the smaller of the two: the background, farther away);
//     the pixels before the first valid one take its value, those after the last valid one
//     take that one's;
//  2. each column: the rows above the first valid pixel take its value, those below the last
//     valid one take that one's.
// A row with no valid pixel between rows with one stays invalid; it is then scored as the
// devkit scores it: disparity -1 (its stored invalid value), flow (0, 0). A map without any
// valid pixel is all invalid. Invalid: disparity <= 0, flow valid == 0; filled flow is valid.
void interpolate_background(data::ScalarMap& disparity);
void interpolate_background(data::FlowMap& flow);

struct OutlierThresholds {
  double abs_px = 3.0;  // end-point error in pixels
  double rel = 0.05;    // fraction of the ground-truth magnitude
};

// err > abs AND err > rel * magnitude (written without a division: gt flow may be 0).
inline bool is_outlier(double error, double gt_magnitude, const OutlierThresholds& t = {}) {
  return error > t.abs_px && error > t.rel * gt_magnitude;
}

struct OutlierRate {
  size_t outliers = 0, pixels = 0;
  void add(bool outlier) {
    ++pixels;
    outliers += outlier ? 1 : 0;
  }
  double rate() const { return pixels ? double(outliers) / double(pixels) : 0.0; }  // 0..1
};

struct RegionRates {
  OutlierRate bg, fg, all;  // bg / fg only count frames that have an obj_map
};

struct SceneFlowMetrics {
  RegionRates d1, d2, fl, sf;
  size_t images = 0;
};

// One frame's maps; any may be null (then the measures that need it are skipped for the
// frame). Every present map must have the size of the first present ground truth.
struct SceneFlowFrame {
  const data::ScalarMap* gt_disp0 = nullptr;   // disp_occ_0
  const data::ScalarMap* gt_disp1 = nullptr;   // disp_occ_1
  const data::FlowMap* gt_flow = nullptr;      // flow_occ
  const data::LabelMap* obj_map = nullptr;
  const data::ScalarMap* pred_disp0 = nullptr;
  const data::ScalarMap* pred_disp1 = nullptr;  // disp_next: frame t+1's disparity in frame t
  const data::FlowMap* pred_flow = nullptr;
};

class SceneFlowAccumulator {
 public:
  explicit SceneFlowAccumulator(OutlierThresholds t = {}) : thresholds_(t) {}
  // Error (naming the maps and sizes) on a size mismatch.
  void add(const SceneFlowFrame& frame);
  const SceneFlowMetrics& result() const { return metrics_; }

 private:
  OutlierThresholds thresholds_;
  SceneFlowMetrics metrics_;
};

}  // namespace epc::eval
