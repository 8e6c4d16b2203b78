// The protocols end to end on tiny KITTI-layout folders (eval_fixtures.hpp) and on the real
// KITTI 2015 sample: pairing, loading, size checks, missing files, resizing.
#include <gtest/gtest.h>

#include <cmath>

#include "data/velodyne.hpp"
#include "engine/error.hpp"
#include "eval/protocols.hpp"
#include "eval/report.hpp"
#include "tests/eval/eval_fixtures.hpp"

namespace {

using namespace epc;
using namespace epc::eval;
using namespace epc::eval::test;

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(Kitti2015Protocol, PerfectPredictionsScoreZero) {
  TempDir dir;
  write_kitti2015_gt(dir.path / "gt");
  write_perfect_predictions(dir.path / "pred");
  for (const std::string kind : {"depth", "disp"}) {
    DepthProtocolOptions o;
    o.gt = dir.path / "gt";
    o.pred = dir.path / "pred";
    o.pred_kind = kind;
    o.error_maps = dir.path / "maps";
    const auto r = evaluate_depth(o);
    EXPECT_EQ(r.frames, 2u);
    EXPECT_EQ(r.all.images, 2u);
    EXPECT_EQ(r.all.pixels, 2u * 40u);  // the invalid top row is not scored
    EXPECT_DOUBLE_EQ(r.all.abs_rel, 0) << kind;
    EXPECT_DOUBLE_EQ(r.all.a1, 1);
    ASSERT_TRUE(r.has_regions);
    EXPECT_EQ(r.fg.pixels, 2u * 12u);
    EXPECT_EQ(r.bg.pixels, 2u * 28u);
    EXPECT_EQ(r.baseline_name, "test gt mean");
    EXPECT_GT(r.baseline.abs_rel, 0.1);  // one depth everywhere is wrong on a scene with 3 depths
  }
  EXPECT_TRUE(fs::exists(dir.path / "maps" / "depth" / "000001_10.png"));

  SceneFlowProtocolOptions sf;
  sf.gt = dir.path / "gt";
  sf.pred = dir.path / "pred";
  sf.error_maps = dir.path / "maps";
  const auto s = evaluate_scene_flow(sf);
  EXPECT_TRUE(s.has_d1 && s.has_d2 && s.has_fl && s.has_obj_map);
  EXPECT_EQ(s.metrics.sf.all.pixels, 2u * 39u);  // valid in disp (40) and flow (47): 39
  EXPECT_EQ(s.metrics.sf.all.outliers, 0u);
  EXPECT_EQ(s.metrics.d1.fg.pixels, 24u);
  for (const char* m : {"d1", "d2", "fl"}) EXPECT_TRUE(fs::exists(dir.path / "maps" / m / "000000_10.png")) << m;

  SegProtocolOptions seg;
  seg.gt = dir.path / "gt";
  seg.pred = dir.path / "pred";
  const auto g = evaluate_segmentation(seg);
  ASSERT_EQ(g.rows.size(), 1u);
  EXPECT_DOUBLE_EQ(g.rows[0].metrics.mean_iou, 1.0);
  EXPECT_EQ(g.rows[0].metrics.pixels, 2u * 48u);
}

TEST(Kitti2015Protocol, ScaledDepthAndMedianScaling) {
  TempDir dir;
  write_kitti2015_gt(dir.path / "gt");
  write_perfect_predictions(dir.path / "pred");
  for (const auto& f : fs::directory_iterator(dir.path / "pred" / "depth")) {
    auto d = data::read_kitti_scalar_png(f.path());
    for (float& v : d.values) v *= 2;
    data::write_kitti_scalar_png(f.path(), d);
  }
  DepthProtocolOptions o;
  o.gt = dir.path / "gt";
  o.pred = dir.path / "pred";
  EXPECT_NEAR(evaluate_depth(o).all.abs_rel, 1.0, 1e-9);
  o.metrics.median_scaling = true;
  const auto r = evaluate_depth(o);
  EXPECT_NEAR(r.all.abs_rel, 0.0, 1e-9);
  ASSERT_EQ(r.scale_ratios.size(), 2u);
  EXPECT_NEAR(r.scale_ratios[0], 0.5, 1e-9);
}

// With epc-synth's poses/ the moving pixels are classed by the static explanation of their
// true flow. The fixture's camera drives 1 m forward; the car's rows move along its path:
// frame 000000 row 2 (depth 4) at half the camera's speed (D' = 2 D), row 3 (depth 2) faster
// than the camera (no finite D'; 0.8, 0.6, 0.4, 0.2 px from the point at infinity for x = 0..3,
// so two at infinity and two unexplained); frame 000001 row 2 towards the camera at 1 m per
// frame (D' = D / 2), row 3 static (D' = D). A perfect prediction scores 0 in every class.
TEST(Kitti2015Protocol, MovingPixelsAreClassedByTheStaticExplanationOfTheirFlow) {
  TempDir dir;
  const fs::path gt = dir.path / "gt", t = gt / "training";
  write_kitti2015_gt(gt);
  write_perfect_predictions(dir.path / "pred");
  Eigen::Isometry3d moved = Eigen::Isometry3d::Identity();
  moved.translation() = Eigen::Vector3d(0, 0, 1);  // camera 2 at _11, in the frame of _10
  const double cx = 4, cy = 3;  // f = 100 cancels
  fs::create_directories(t / "poses");
  for (const std::string id : {"000000", "000001"}) {
    data::write_kitti_poses(t / "poses" / (id + ".txt"), {Eigen::Isometry3d::Identity(), moved});
    data::FlowMap flow = flow_fixture();
    for (int y = 2; y <= 3; ++y)
      for (int x = 0; x < (y == 2 ? kW : 4); ++x) {
        const double D = y == 2 ? 4.0 : 2.0;
        const double speed = id == "000000" ? (y == 2 ? 0.5 : 1.5) : (y == 2 ? -1.0 : 0.0);
        const double z = D + speed - 1.0;  // depth in frame _11
        const size_t k = size_t(y * kW + x);
        flow.u[k] = float((x - cx) * D / z + cx - x);
        flow.v[k] = float((y - cy) * D / z + cy - y);
        flow.valid[k] = 1;
      }
    data::write_kitti_flow_png(t / "flow_occ" / (id + "_10.png"), flow);
  }
  DepthProtocolOptions o;
  o.gt = gt;
  o.pred = dir.path / "pred";
  const DepthReport r = evaluate_depth(o);
  ASSERT_EQ(r.motion_classes.size(), 5u);
  const size_t pixels[] = {8, 4, 8, 2, 2};
  const double ratio[] = {0.5, 1.0, 2.0, 0.0, 0.0};
  for (size_t c = 0; c < 5; ++c) {
    const MotionClassRow& row = r.motion_classes[c];
    EXPECT_EQ(int(row.motion), int(c));
    EXPECT_EQ(row.pixels, pixels[c]) << motion_class_name(row.motion);
    EXPECT_NEAR(row.median_static_ratio, ratio[c], 0.05 * ratio[c] + 1e-12) << motion_class_name(row.motion);
    EXPECT_NEAR(row.median_pred_ratio, 1.0, 1e-6);
    EXPECT_EQ(row.metrics.pixels, pixels[c]);
    EXPECT_NEAR(row.metrics.abs_rel, 0.0, 1e-6);
  }
  const nlohmann::json j = to_json(r);
  ASSERT_EQ(j.at("moving_by_static_depth").size(), 5u);
  EXPECT_EQ(j["moving_by_static_depth"][2]["class"], "D' > 1.1 D");
  EXPECT_EQ(j["moving_by_static_depth"][3]["median_static_ratio"], nullptr);
  EXPECT_NE(depth_table(r, "m").find("no static D'"), std::string::npos);
  // Twice the true depth: ratio 2 and Abs Rel 1 in every class; median scaling undoes it.
  for (const auto& e : fs::directory_iterator(dir.path / "pred" / "depth")) {
    auto d = data::read_kitti_scalar_png(e.path());
    for (float& v : d.values) v *= 2;
    data::write_kitti_scalar_png(e.path(), d);
  }
  for (const bool scaling : {false, true}) {
    o.metrics.median_scaling = scaling;
    const DepthReport twice = evaluate_depth(o);
    ASSERT_EQ(twice.motion_classes.size(), 5u);
    for (const MotionClassRow& row : twice.motion_classes) {
      EXPECT_NEAR(row.median_pred_ratio, scaling ? 1.0 : 2.0, 1e-6) << motion_class_name(row.motion);
      EXPECT_NEAR(row.metrics.abs_rel, scaling ? 0.0 : 1.0, 1e-6) << motion_class_name(row.motion);
    }
  }
  o.metrics.median_scaling = false;
  // Without the poses (real KITTI 2015) there are no classes.
  fs::remove_all(t / "poses");
  EXPECT_TRUE(evaluate_depth(o).motion_classes.empty());
}

TEST(Kitti2015Protocol, FlowOutlierRate) {
  TempDir dir;
  write_kitti2015_gt(dir.path / "gt");
  write_perfect_predictions(dir.path / "pred");
  // Frame 000000: 4 pixels 5 px off (> 3 px and > 5 % of |(10, -2)| = 0.51), one 2 px off (not).
  auto f = flow_fixture();
  for (size_t i : {0u, 1u, 20u, 30u}) f.u[i] += 5;
  f.v[40] += 2;
  data::write_kitti_flow_png(dir.path / "pred" / "flow" / "000000_10.png", f);
  SceneFlowProtocolOptions o;
  o.gt = dir.path / "gt";
  o.pred = dir.path / "pred";
  const auto r = evaluate_scene_flow(o);
  EXPECT_EQ(r.metrics.fl.all.pixels, 2u * 47u);
  EXPECT_EQ(r.metrics.fl.all.outliers, 4u);
  EXPECT_EQ(r.metrics.fl.fg.outliers, 1u);  // pixel 20 is in the car
  EXPECT_EQ(r.metrics.d1.all.outliers, 0u);
}

TEST(Kitti2015Protocol, SizeMismatchIsAnErrorUnlessResizeIsAsked) {
  TempDir dir;
  write_kitti2015_gt(dir.path / "gt");
  write_perfect_predictions(dir.path / "pred");
  // A half-resolution disparity of 13.5 px everywhere is 27 px at full resolution.
  const data::ScalarMap half{kW / 2, kH / 2, std::vector<float>(size_t(kW / 2) * (kH / 2), 13.5f)};
  const fs::path file = dir.path / "pred" / "disp" / "000000_10.png";
  data::write_kitti_scalar_png(file, half);
  SceneFlowProtocolOptions o;
  o.gt = dir.path / "gt";
  o.pred = dir.path / "pred";
  const std::string msg = error_of([&] { evaluate_scene_flow(o); });
  EXPECT_NE(msg.find(file.string()), std::string::npos) << msg;
  EXPECT_NE(msg.find("4x3"), std::string::npos) << msg;
  EXPECT_NE(msg.find("8x6"), std::string::npos) << msg;
  EXPECT_NE(msg.find("disp_occ_0/000000_10.png"), std::string::npos) << msg;
  o.resize = true;
  const auto r = evaluate_scene_flow(o);
  // Rows 0 (invalid) and 2 (13.5 px ground truth, now 27) aside, every pixel is exact.
  EXPECT_EQ(r.metrics.d1.all.outliers, 8u);
}

TEST(Kitti2015Protocol, MissingFilesAreNamed) {
  TempDir dir;
  write_kitti2015_gt(dir.path / "gt");
  write_perfect_predictions(dir.path / "pred");
  const fs::path gone = dir.path / "pred" / "depth" / "000001_10.png";
  fs::remove(gone);
  DepthProtocolOptions o;
  o.gt = dir.path / "gt";
  o.pred = dir.path / "pred";
  EXPECT_NE(error_of([&] { evaluate_depth(o); }).find(gone.string()), std::string::npos);
  o.allow_missing = true;
  const auto r = evaluate_depth(o);
  EXPECT_EQ(r.all.images, 1u);
  ASSERT_EQ(r.missing.size(), 1u);
  EXPECT_EQ(r.missing[0], "000001_10");

  o.gt = dir.path / "nowhere";
  EXPECT_NE(error_of([&] { evaluate_depth(o); }).find((dir.path / "nowhere").string()), std::string::npos);
  // No per-frame calibration and no --calib: the missing file is named.
  fs::remove_all(dir.path / "gt" / "training" / "calib_cam_to_cam");
  o.gt = dir.path / "gt";
  EXPECT_NE(error_of([&] { evaluate_depth(o); }).find("calib_cam_to_cam/000000.txt"), std::string::npos);
}

TEST(SegProtocol, BaselinesFromRigidErrorAndResidual) {
  TempDir dir;
  write_kitti2015_gt(dir.path / "gt");
  const fs::path pred = dir.path / "pred";
  fs::create_directories(pred / "rigid_error");
  fs::create_directories(pred / "residual");
  fs::create_directories(pred / "residual_flow");
  const auto obj = obj_map_fixture();
  for (const std::string key : {"000000_10", "000001_10"}) {
    std::vector<uint16_t> rigid(obj.labels.size());
    data::ScalarMap residual{kW, kH, std::vector<float>(obj.labels.size())};
    for (size_t i = 0; i < rigid.size(); ++i) {
      rigid[i] = obj.labels[i] ? 30000 : 1000;                    // 0.46 vs 0.015
      residual.values[i] = obj.labels[i] ? 1.5f + 0.01f * float(i % 3) : 0.01f * float(i % 2);
    }
    data::png_encode(pred / "rigid_error" / (key + ".png"), kW, kH, 1, 16, nullptr, rigid.data());
    data::write_kitti_scalar_png(pred / "residual" / (key + ".png"), residual);
    // The residual flow marks half of the car (1.5 px against 0.2 px): 6 of its 12 pixels.
    data::ScalarMap residual_flow{kW, kH, std::vector<float>(obj.labels.size(), 0.2f)};
    for (size_t i = 0; i < rigid.size(); ++i)
      if (obj.labels[i] && i < 22) residual_flow.values[i] = 1.5f;
    data::write_kitti_scalar_png(pred / "residual_flow" / (key + ".png"), residual_flow);
  }
  SegProtocolOptions o;
  o.gt = dir.path / "gt";
  o.pred = pred;
  const auto r = evaluate_segmentation(o);
  ASSERT_EQ(r.rows.size(), 3u);
  EXPECT_EQ(r.rows[0].source, "rigid_error");
  EXPECT_DOUBLE_EQ(r.rows[0].metrics.pixel_acc, 1.0);
  EXPECT_EQ(r.rows[1].source, "residual");
  EXPECT_DOUBLE_EQ(r.rows[1].metrics.pixel_acc, 1.0);  // the GMM finds the car
  EXPECT_EQ(r.rows[2].source, "residual_flow");
  EXPECT_EQ(r.rows[2].name, "residual 2D flow |F - F_rigid| GMM");
  EXPECT_EQ(r.rows[2].confusion.count(1, 1), 2u * 6u);  // the marked half of the car in both frames
  EXPECT_EQ(r.rows[2].confusion.count(1, 0), 2u * 6u);
  EXPECT_EQ(r.rows[2].confusion.count(0, 1), 0u);
  o.residual_rule = MaskRule::threshold;
  o.residual_threshold = 2.0f;  // above every value: nothing moving
  o.residual_flow_rule = MaskRule::threshold;
  o.residual_flow_threshold = 0.1f;  // below every value: everything moving
  const auto t = evaluate_segmentation(o);
  EXPECT_EQ(t.rows[1].confusion.count(1, 0), 2u * 12u);
  EXPECT_EQ(t.rows[2].name, "residual 2D flow |F - F_rigid| > 0.1 px");
  EXPECT_EQ(t.rows[2].confusion.count(0, 1), 2u * (size_t(kW) * kH - 12u));
}

TEST(EigenProtocol, DenseAndVelodyneGroundTruthWithGargCrop) {
  TempDir dir;
  const fs::path root = dir.path / "raw", drive = root / "2000_01_01" / "2000_01_01_drive_0001_sync";
  write_text(root / "2000_01_01" / "calib_cam_to_cam.txt", calib_text());
  // velodyne (x forward, y left, z up) -> camera (x right, y down, z forward).
  write_text(root / "2000_01_01" / "calib_velo_to_cam.txt", "R: 0 -1 0 0 0 -1 1 0 0\nT: 0 0 0\n");
  data::ImageRGB image{kW, kH, std::vector<uint8_t>(size_t(kW) * kH * 3, 128)};
  fs::create_directories(drive / "image_02" / "data");
  data::write_png_rgb(drive / "image_02" / "data" / "0000000000.png", image);
  data::write_png_rgb(drive / "image_02" / "data" / "0000000001.png", image);
  // Frame 0: dense ground truth of 10 m; frame 1: one Velodyne point 10 m ahead.
  fs::create_directories(drive / "proj_depth" / "groundtruth" / "image_02");
  data::write_kitti_scalar_png(drive / "proj_depth" / "groundtruth" / "image_02" / "0000000000.png",
                               {kW, kH, std::vector<float>(size_t(kW) * kH, 10.0f)});
  fs::create_directories(drive / "velodyne_points" / "data");
  data::write_velodyne_bin(drive / "velodyne_points" / "data" / "0000000001.bin", {{10.0f, 0.0f, 0.0f, 1.0f}});
  write_text(dir.path / "split.txt", "2000_01_01/2000_01_01_drive_0001_sync 0 l\n2000_01_01/2000_01_01_drive_0001_sync 1 l\n");

  const auto frames = list_raw_depth(root, dir.path / "split.txt");
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].key, "2000_01_01_drive_0001_sync_0000000000");
  EXPECT_FALSE(frames[0].velodyne);
  EXPECT_TRUE(frames[1].velodyne);
  const auto scan = load_raw_depth_gt(frames[1]);
  // P_rect_02 = K [I | (-0.06, 0, 0)]: u = (4 * 10 - 6) / 10 = 3.4, v = 3; rounded, minus the
  // MATLAB offset: pixel (2, 2), and nothing else.
  size_t written = 0;
  for (float v : scan.values) written += v > 0 ? 1 : 0;
  EXPECT_EQ(written, 1u);
  EXPECT_FLOAT_EQ(scan.values[size_t(2 * kW + 2)], 10.0f);

  const fs::path pred = dir.path / "pred" / "depth";
  fs::create_directories(pred);
  data::ScalarMap p{kW, kH, std::vector<float>(size_t(kW) * kH, 10.0f)};
  p.values[0] = 40;  // outside the Garg crop (rows 2..5, columns 0..7 at 8x6): not scored
  for (const auto& f : frames) data::write_kitti_scalar_png(pred / (f.key + ".png"), p);
  DepthProtocolOptions o;
  o.split = DepthSplit::eigen;
  o.gt = root;
  o.pred = dir.path / "pred";
  o.split_file = dir.path / "split.txt";
  o.metrics.garg_crop = true;
  const auto r = evaluate_depth(o);
  EXPECT_EQ(r.all.images, 2u);
  EXPECT_EQ(r.all.pixels, size_t(5 - 2) * 7u + 1u);  // crop of 8x6: rows [2, 5), columns [0, 7)
  EXPECT_DOUBLE_EQ(r.all.abs_rel, 0.0);
  // A split line whose ground truth is absent names the file.
  write_text(dir.path / "bad_split.txt", "2000_01_01/2000_01_01_drive_0001_sync 7 l\n");
  EXPECT_NE(error_of([&] { list_raw_depth(root, dir.path / "bad_split.txt"); }).find("0000000007.png"),
            std::string::npos);
}

TEST(PoseProtocol, ScaledTrajectoryAndSummary) {
  TempDir dir;
  std::vector<Eigen::Isometry3d> gt, pred;
  for (int i = 0; i < 12; ++i) {
    const double z = 0.8 * i, x = 0.1 * std::sin(double(i));
    gt.emplace_back(Eigen::Translation3d(x, 0, z));
    if (i >= 3 && i < 10) pred.emplace_back(Eigen::Translation3d(2 * (x - 0.1 * std::sin(3.0)), 0, 2 * (z - 2.4)));
  }
  data::write_kitti_poses(dir.path / "gt.txt", gt);
  fs::create_directories(dir.path / "pred");
  data::write_kitti_poses(dir.path / "pred" / "poses.txt", pred);
  PoseProtocolOptions o;
  o.gt_poses = dir.path / "gt.txt";
  o.pred = dir.path / "pred";
  // 7 poses against 12 without summary.json: which frames they are is unknown.
  EXPECT_NE(error_of([&] { evaluate_pose(o); }).find("poses.txt"), std::string::npos);
  std::string summary = "{\"frames\": [";
  for (int i = 3; i < 10; ++i)
    summary += std::string(i > 3 ? "," : "") + "{\"key\": \"d_sync_" + std::to_string(1000000000 + i).substr(0) +
               "\", \"source\": \"x\"}";
  write_text(dir.path / "pred" / "summary.json", summary + "]}");
  // Keys end in 1000000003..: out of range of 12 poses.
  EXPECT_NE(error_of([&] { evaluate_pose(o); }).find("summary.json"), std::string::npos);
  summary = "{\"frames\": [";
  for (int i = 3; i < 10; ++i) summary += std::string(i > 3 ? "," : "") + "{\"key\": \"drive_sync_000000000" + std::to_string(i) + "\"}";
  write_text(dir.path / "pred" / "summary.json", summary + "]}");
  const auto r = evaluate_pose(o);
  EXPECT_EQ(r.first_frame, 3u);
  EXPECT_EQ(r.ate.snippets, 3u);
  EXPECT_NEAR(r.ate.mean, 0, 1e-9);
}

TEST(RealKitti2015, GroundTruthAsPredictionScoresZero) {
  const fs::path sample = fs::path(EPC_SHARED_DATA_DIR) / "kitti2015_tiny";
  if (!fs::exists(sample)) GTEST_SKIP() << sample << " not present";
  TempDir dir;
  fs::create_directories(dir.path / "pred" / "disp");
  fs::create_directories(dir.path / "pred" / "disp_next");
  for (const auto& f : fs::directory_iterator(sample / "training" / "disp_occ_0"))
    fs::copy_file(f.path(), dir.path / "pred" / "disp" / f.path().filename());
  for (const auto& f : fs::directory_iterator(sample / "training" / "disp_occ_1"))
    fs::copy_file(f.path(), dir.path / "pred" / "disp_next" / f.path().filename());

  DepthProtocolOptions o;
  o.gt = sample;
  o.pred = dir.path / "pred";
  o.pred_kind = "disp";
  o.calib = sample / "calib_cam_to_cam_2011_09_26.txt";
  const auto r = evaluate_depth(o);
  EXPECT_EQ(r.frames, 4u);
  EXPECT_EQ(r.all.images, 4u);
  EXPECT_GT(r.all.pixels, 4u * 50000u);
  EXPECT_DOUBLE_EQ(r.all.abs_rel, 0);
  EXPECT_DOUBLE_EQ(r.all.rmse, 0);
  EXPECT_EQ(r.fg.images, 3u);  // 000046 has no obj_map
  EXPECT_GT(r.fg.pixels, 0u);

  SceneFlowProtocolOptions s;
  s.gt = sample;
  s.pred = dir.path / "pred";
  const auto f = evaluate_scene_flow(s);
  EXPECT_FALSE(f.has_fl);  // the sample has no flow ground truth
  EXPECT_EQ(f.metrics.d1.all.outliers, 0u);
  EXPECT_GT(f.metrics.d1.all.pixels, 0u);
  EXPECT_EQ(f.metrics.d2.all.outliers, 0u);
  EXPECT_GT(f.metrics.d2.fg.pixels, 0u);
}

}  // namespace
