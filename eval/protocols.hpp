#pragma once
// Evaluation protocols: which ground-truth frames a benchmark has, where the prediction of each
// frame is (the PRED/<kind>/<key>.png contract of docs/eval.md, written by epc-infer), loading
// and pairing both with the checks that keep a number honest (sizes, missing files), and the
// four evaluations behind epc-eval: depth, scene flow, moving-object segmentation and pose.
//
// Bad input is an epc::Error naming the file: a missing ground-truth folder or file, a
// prediction whose size differs from its ground truth (both files and sizes; `resize` makes
// the resampling explicit instead), a frame without prediction (unless `allow_missing`, which
// leaves the frame out and lists it in the report).
#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "data/kitti_io.hpp"
#include "eval/depth_metrics.hpp"
#include "eval/flow_metrics.hpp"
#include "eval/monocular_ambiguity.hpp"
#include "eval/pose_metrics.hpp"
#include "eval/seg_metrics.hpp"

namespace epc::eval {

namespace fs = std::filesystem;

// ---- Predictions: PRED/<kind>/<key>.png ----
class PredictionStore {
 public:
  explicit PredictionStore(fs::path root);  // Error if root is not a directory
  const fs::path& root() const { return root_; }
  fs::path file(const std::string& kind, const std::string& key) const { return root_ / kind / (key + ".png"); }
  bool has_kind(const std::string& kind) const;  // the folder PRED/<kind> exists
  bool has(const std::string& kind, const std::string& key) const;

 private:
  fs::path root_;
};

// Keys of the contract. KITTI raw: "<drive folder>_<frame, 10 digits>" of the left camera.
std::string kitti_raw_key(const std::string& drive, long long frame);  // drive "<date>/<drive>_sync"

// Bilinear resampling of a dense map (pixel-centre mapping, align_corners = false, edges
// clamped), used only when the user asks for --resize. Invalid (0) pixels are not treated
// specially: predictions are dense.
std::vector<float> resize_bilinear(const std::vector<float>& src, int src_width, int src_height, int width,
                                   int height);

// Predicted maps checked against the ground truth's size (width x height, from gt_file).
// Without `resize` a different size is an Error naming both files and sizes; with it the map
// is resampled, disparities multiplied by width / source width and flow u, v by the factor of
// their axis (a shift of n source pixels is n * s target pixels).
// With `interpolate_background` a disparity or flow map is first filled as the KITTI devkit
// does (eval/flow_metrics.hpp), at its own size, before any resampling.
struct PredictionLoad {
  int width = 0, height = 0;  // of the ground truth
  fs::path gt_file;           // for messages
  bool resize = false;
  bool interpolate_background = false;
};
data::ScalarMap load_predicted_depth(const fs::path& file, const PredictionLoad& to);      // metres
data::ScalarMap load_predicted_disparity(const fs::path& file, const PredictionLoad& to);  // px, rescaled
data::FlowMap load_predicted_flow(const fs::path& file, const PredictionLoad& to);         // px, rescaled
// mask/: 8-bit grey, value / 255. rigid_error/: 16-bit grey, value / 65535. Either depth
// accepted for both (value / max of its depth), so the reader insists on grey only.
std::vector<float> load_predicted_unit_map(const fs::path& file, const PredictionLoad& to);
std::vector<float> load_predicted_residual(const fs::path& file, const PredictionLoad& to);  // metres

// ---- KITTI 2015 ground truth: <root>/{disp_occ_0,...}/NNNNNN_10.png ----
struct Kitti2015Frame {
  std::string key;  // "000123_10"
  // Empty path = the frame has no such file.
  fs::path disp_occ_0, disp_noc_0, disp_occ_1, disp_noc_1, flow_occ, flow_noc, obj_map, calib;
  // epc-synth's extra (not in KITTI): poses/NNNNNN.txt, camera 2 to world at _10 and _11.
  fs::path poses;
};
// root: the training/ folder or the folder holding it. Frames are the union of the _10 files
// of the ground-truth folders, sorted. Error if root has none of them.
std::vector<Kitti2015Frame> list_kitti2015(const fs::path& root);
fs::path kitti2015_training_dir(const fs::path& root);

// f (P_rect_02's fx, pixels) and B (b3 - b2, metres) for disparity <-> depth. Error if the
// calibration's S_rect_02 is not the image's size (a calibration of another camera set-up).
struct StereoGeometry {
  double focal = 0, baseline = 0;
};
StereoGeometry stereo_geometry(const fs::path& cam_to_cam_file, int width, int height);
// depth = f B / d where d > 0, else 0 (invalid).
std::vector<float> disparity_to_depth(const std::vector<float>& disparity, const StereoGeometry& g);

// ---- KITTI raw (Eigen split) depth ground truth ----
enum class RawDepthSource {
  automatic,  // the Velodyne scan when it exists, else the dense proj_depth/groundtruth PNG
  velodyne,   // <drive>/velodyne_points/data/<frame>.bin projected (data/velodyne.hpp)
  dense,      // <drive>/proj_depth/groundtruth/image_02/<frame>.png (KITTI depth / epc-synth)
};
struct RawDepthFrame {
  std::string key;       // kitti_raw_key
  std::string drive;     // "<date>/<drive>_sync"
  long long frame = 0;
  fs::path gt_file;      // the .bin or the .png
  bool velodyne = false;
  fs::path cam_to_cam, velo_to_cam;  // <root>/<date>/calib_*.txt (velo_to_cam only for scans)
};
// split_file: monodepth2 lines "<date>/<drive>_sync <frame> l" (right-camera lines are an
// Error: the prediction contract keys left images); every listed frame must have ground truth
// (Error naming the file). Without a split: every frame of image_02/data/ that has ground
// truth, drives sorted.
std::vector<RawDepthFrame> list_raw_depth(const fs::path& root, const fs::path& split_file,
                                          RawDepthSource source = RawDepthSource::automatic);
// Sparse or dense depth (metres, 0 invalid) at the image size (S_rect_02 for scans). As
// monodepth2's export_gt_depth.py for the Eigen split: the Velodyne x as depth, MATLAB offset.
data::ScalarMap load_raw_depth_gt(const RawDepthFrame& frame);
// The train-mean baseline's constant from dense ground-truth PNGs (KITTI 16-bit depth), in
// order; no valid pixel leaves pixels() at 0.
MeanDepthBaseline train_mean_of_pngs(const std::vector<fs::path>& files, const DepthEvalOptions& options);

// ---- Depth ----
enum class DepthSplit { kitti2015, eigen };
struct DepthProtocolOptions {
  DepthSplit split = DepthSplit::kitti2015;
  fs::path gt, pred;
  fs::path split_file;             // eigen: the test split (optional)
  RawDepthSource source = RawDepthSource::automatic;
  fs::path calib;                  // kitti2015: used where calib_cam_to_cam/NNNNNN.txt is absent
  std::string pred_kind = "depth";  // "depth" (metres) or "disp" (pixels, depth = f B / d)
  DepthEvalOptions metrics;         // garg_crop is set for eigen by the caller (epc-eval does)
  bool resize = false, allow_missing = false;
  fs::path error_maps;  // non-empty: <dir>/depth/<key>.png
  // Train-mean baseline: the training depths, a folder of KITTI depth PNGs (searched
  // recursively) or, with train_split, a KITTI raw root read like the Eigen ground truth.
  fs::path train_gt, train_split;
};
// The moving pixels (obj_map > 0) of one class of monocular_ambiguity.hpp, where the frames
// have true flow (flow_occ) and camera motion (poses/, epc-synth): how far a static point could
// stand in for them, and how the prediction scores on them.
struct MotionClassRow {
  MotionClass motion = MotionClass::unexplained;
  size_t pixels = 0;                // moving pixels with valid flow and depth of this class
  double median_static_ratio = 0;   // median D' / D (explained classes; 0 for unexplained)
  double median_pred_ratio = 0;     // median prediction / D (median-scaled when asked)
  DepthMetrics metrics;
};

struct DepthReport {
  std::string protocol;            // "kitti2015" or "eigen"
  DepthEvalOptions metrics;
  DepthMetrics all, bg, fg;
  bool has_regions = false;        // obj_map existed for some frame: bg / fg are meaningful
  std::string baseline_name;       // "train mean" or "test gt mean" (the fallback)
  double baseline_depth = 0;       // the constant, metres
  DepthMetrics baseline;
  std::vector<double> scale_ratios;  // median scaling: per image
  std::vector<MotionClassRow> motion_classes;  // empty unless some frame has flow and poses
  size_t frames = 0;               // ground-truth frames of the split
  std::vector<std::string> missing;  // keys left out for want of a prediction (allow_missing)
};
DepthReport evaluate_depth(const DepthProtocolOptions& options);

// ---- Scene flow (KITTI 2015) ----
struct SceneFlowProtocolOptions {
  fs::path gt, pred;
  bool resize = false, allow_missing = false;
  // Invalid predicted pixels: filled by the devkit's background interpolation (true, as the
  // KITTI leaderboard scores), or scored with their stored value 0 (false).
  bool interpolate_background = true;
  OutlierThresholds thresholds;
  fs::path error_maps;  // <dir>/{d1,d2,fl}/<key>.png
};
struct SceneFlowReport {
  SceneFlowMetrics metrics;
  bool has_d1 = false, has_d2 = false, has_fl = false, has_obj_map = false;
  bool interpolate_background = true;  // as in the options
  size_t frames = 0;
  std::vector<std::string> missing;
};
SceneFlowReport evaluate_scene_flow(const SceneFlowProtocolOptions& options);

// ---- Moving-object segmentation (KITTI 2015 obj_map) ----
enum class MaskRule { gmm, threshold };
struct SegProtocolOptions {
  fs::path gt, pred;
  bool resize = false, allow_missing = false;
  float mask_threshold = 0.5f;          // S > 0.5 is moving
  MaskRule rigid_rule = MaskRule::threshold;
  float rigid_threshold = 0.1f;         // rigid photometric error (in [0, 1]) above: moving
  MaskRule residual_rule = MaskRule::gmm;
  float residual_threshold = 0.5f;      // |M_d| (metres) above: moving
  MaskRule residual_flow_rule = MaskRule::gmm;
  float residual_flow_threshold = 1.0f; // |F - F_rigid| (pixels) above: moving
  size_t gmm_fit_samples = 20000;       // EM is fit on an evenly strided subset of the image
};
struct SegRow {
  std::string name, source;  // e.g. "S > 0.5", "mask"
  BinaryConfusion confusion;
  SegMetrics metrics;
};
struct SegReport {
  std::vector<SegRow> rows;
  size_t frames = 0;
  std::vector<std::string> missing;
};
SegReport evaluate_segmentation(const SegProtocolOptions& options);
// The GMM (or threshold) mask of one image, as evaluate_segmentation computes it.
std::vector<uint8_t> baseline_mask(const std::vector<float>& values, MaskRule rule, float threshold,
                                   size_t gmm_fit_samples);

// ---- Pose ----
struct PoseProtocolOptions {
  fs::path gt_poses;  // KITTI odometry poses of every frame of the sequence
  fs::path pred;      // PRED/ with poses.txt (and optionally summary.json)
  size_t snippet_length = 5;
};
struct PoseReport {
  AteResult ate;
  size_t frames = 0;
  size_t snippet_length = 0;
  size_t first_frame = 0;  // index into gt_poses of the first predicted pose
};
// With PRED/summary.json the frame numbers are the keys' trailing digits (a KITTI raw key's
// 10-digit frame, an image stem's number); they must be consecutive and inside gt_poses.
// Without it the predicted poses are frames 0..N-1 of the ground truth.
PoseReport evaluate_pose(const PoseProtocolOptions& options);

}  // namespace epc::eval
