// epc-eval: scores epc-infer's predictions (PRED/<kind>/<key>.png, docs/eval.md) against KITTI
// (or KITTI-like synthetic) ground truth: depth (KITTI 2015 / Eigen split), scene flow (D1, D2,
// FL, SF), moving-object segmentation and pose (ATE). Prints the paper-style table; --json
// writes the numbers, --error-maps the KITTI log-colour error images.
#include <CLI/CLI.hpp>

#include <fstream>
#include <iostream>
#include <map>
#include <string>

#include "engine/error.hpp"
#include "eval/protocols.hpp"
#include "eval/report.hpp"

namespace {

struct Common {
  std::string gt, pred, json, error_maps, method;
  bool resize = false, allow_missing = false;
};

void add_common(CLI::App* cmd, Common& c, bool with_error_maps, bool with_resize) {
  cmd->add_option("--gt", c.gt, "ground-truth root")->required();
  cmd->add_option("--pred", c.pred, "prediction folder written by epc-infer (PRED/<kind>/<key>.png)")->required();
  cmd->add_option("--json", c.json, "also write the results to this JSON file");
  cmd->add_option("--method", c.method, "row name of the predictions in the table (default: the PRED folder name)");
  if (with_error_maps)
    cmd->add_option("--error-maps", c.error_maps, "write KITTI log-colour error images into this folder");
  if (with_resize) {
    cmd->add_flag("--resize", c.resize,
                  "resample predictions whose size differs from the ground truth (bilinear; disparity and flow values "
                  "rescaled); without it a size mismatch is an error");
    cmd->add_flag("--allow-missing", c.allow_missing,
                  "leave out ground-truth frames without prediction (listed in the report) instead of failing");
  }
}

std::string method_name(const Common& c) {
  if (!c.method.empty()) return c.method;
  std::filesystem::path p(c.pred);
  if (p.filename().empty()) p = p.parent_path();
  return p.filename().string();
}

void write_json(const Common& c, const std::string& command, const nlohmann::json& body) {
  if (c.json.empty()) return;
  nlohmann::json j = {{"command", command}, {"gt", c.gt}, {"pred", c.pred}, {"method", method_name(c)}};
  j[command] = body;
  std::ofstream out(c.json);
  if (!out) throw epc::Error(c.json + ": cannot open for writing");
  out << j.dump(2) << "\n";
  if (!out) throw epc::Error(c.json + ": write failed");
}

}  // namespace

int main(int argc, char** argv) {
  using namespace epc::eval;
  CLI::App app{"epc-eval: evaluate epc-infer predictions against KITTI-layout ground truth (docs/eval.md)"};
  app.require_subcommand(1);

  Common depth_c, sf_c, seg_c, pose_c;
  DepthProtocolOptions depth;
  std::string split = "kitti2015", source = "auto", split_file, calib, train_gt, train_split;
  bool no_crop = false;
  auto* depth_cmd = app.add_subcommand("depth", "depth metrics (Abs Rel, Sq Rel, RMSE, RMSE log, delta < 1.25^k)");
  add_common(depth_cmd, depth_c, true, true);
  depth_cmd->add_option("--split", split, "kitti2015 (disp_occ_0 -> depth with f B / d) or eigen (KITTI raw)")
      ->check(CLI::IsMember({"kitti2015", "eigen"}))
      ->capture_default_str();
  depth_cmd->add_option("--split-file", split_file, "eigen: test split, lines '<date>/<drive>_sync <frame> l'");
  depth_cmd->add_option("--gt-source", source,
                        "eigen: auto (Velodyne scan if present, else proj_depth/groundtruth), velodyne or dense")
      ->check(CLI::IsMember({"auto", "velodyne", "dense"}))
      ->capture_default_str();
  depth_cmd->add_option("--calib", calib, "kitti2015: calib_cam_to_cam file for frames without calib_cam_to_cam/NNNNNN.txt");
  depth_cmd->add_option("--pred-kind", depth.pred_kind, "depth (metres) or disp (pixels, turned into f B / d)")
      ->check(CLI::IsMember({"depth", "disp"}))
      ->capture_default_str();
  depth_cmd->add_flag("--median-scaling", depth.metrics.median_scaling,
                      "scale each prediction by median(gt) / median(pred) (monocular models); off for stereo-trained ones");
  depth_cmd->add_option("--min-depth", depth.metrics.min_depth, "metres")->capture_default_str();
  depth_cmd->add_option("--max-depth", depth.metrics.max_depth, "metres")->capture_default_str();
  depth_cmd->add_flag("--no-garg-crop", no_crop, "eigen: evaluate the whole image instead of Garg's crop");
  depth_cmd->add_option("--train-gt", train_gt,
                        "training depths for the train-mean baseline: a folder of KITTI depth PNGs (recursive) or, "
                        "with --train-split, a KITTI raw root");
  depth_cmd->add_option("--train-split", train_split, "split file of the training frames under --train-gt");

  SceneFlowProtocolOptions sf;
  auto* sf_cmd = app.add_subcommand("sceneflow", "KITTI 2015 D1, D2, FL, SF outlier rates (bg / fg / all)");
  add_common(sf_cmd, sf_c, true, true);
  sf_cmd->add_flag("--interpolate-background,!--no-interpolate", sf.interpolate_background,
                   "fill invalid predicted pixels by the KITTI devkit's background interpolation before scoring (on by "
                   "default, as the leaderboard scores); --no-interpolate scores them as stored (disparity 0, flow 0)")
      ->capture_default_str();

  SegProtocolOptions seg;
  std::string rigid_rule = "threshold", residual_rule = "gmm", residual_flow_rule = "gmm";
  auto* seg_cmd = app.add_subcommand("seg", "moving-object segmentation vs obj_map (pixel acc, mean acc, mean IoU, f.w. IoU)");
  add_common(seg_cmd, seg_c, false, true);
  seg_cmd->add_option("--mask-threshold", seg.mask_threshold, "S above this is moving")->capture_default_str();
  seg_cmd->add_option("--rigid-rule", rigid_rule, "rigid photometric error baseline: threshold or gmm")
      ->check(CLI::IsMember({"threshold", "gmm"}))
      ->capture_default_str();
  seg_cmd->add_option("--rigid-threshold", seg.rigid_threshold, "rigid error in [0, 1] above this is moving")
      ->capture_default_str();
  seg_cmd->add_option("--residual-rule", residual_rule, "residual 3D flow baseline: gmm (per image) or threshold")
      ->check(CLI::IsMember({"threshold", "gmm"}))
      ->capture_default_str();
  seg_cmd->add_option("--residual-threshold", seg.residual_threshold, "|M_d| (metres) above this is moving")
      ->capture_default_str();
  seg_cmd->add_option("--residual-flow-rule", residual_flow_rule, "residual 2D flow baseline: gmm (per image) or threshold")
      ->check(CLI::IsMember({"threshold", "gmm"}))
      ->capture_default_str();
  seg_cmd->add_option("--residual-flow-threshold", seg.residual_flow_threshold,
                      "|F - F_rigid| (pixels) above this is moving")
      ->capture_default_str();

  PoseProtocolOptions pose;
  auto* pose_cmd = app.add_subcommand("pose", "ATE on 5-frame snippets (SfMLearner) against KITTI odometry poses");
  add_common(pose_cmd, pose_c, false, false);
  pose_cmd->add_option("--snippet", pose.snippet_length, "frames per snippet")->capture_default_str();

  CLI11_PARSE(app, argc, argv);

  try {
    if (depth_cmd->parsed()) {
      depth.split = split == "eigen" ? DepthSplit::eigen : DepthSplit::kitti2015;
      depth.gt = depth_c.gt;
      depth.pred = depth_c.pred;
      depth.split_file = split_file;
      depth.source = source == "velodyne" ? RawDepthSource::velodyne
                     : source == "dense"  ? RawDepthSource::dense
                                          : RawDepthSource::automatic;
      depth.calib = calib;
      depth.metrics.garg_crop = depth.split == DepthSplit::eigen && !no_crop;
      depth.resize = depth_c.resize;
      depth.allow_missing = depth_c.allow_missing;
      depth.error_maps = depth_c.error_maps;
      depth.train_gt = train_gt;
      depth.train_split = train_split;
      if (!train_split.empty() && train_gt.empty()) throw epc::Error("--train-split needs --train-gt");
      const auto r = evaluate_depth(depth);
      std::cout << depth_table(r, method_name(depth_c));
      write_json(depth_c, "depth", to_json(r));
    } else if (sf_cmd->parsed()) {
      sf.gt = sf_c.gt;
      sf.pred = sf_c.pred;
      sf.resize = sf_c.resize;
      sf.allow_missing = sf_c.allow_missing;
      sf.error_maps = sf_c.error_maps;
      const auto r = evaluate_scene_flow(sf);
      std::cout << scene_flow_table(r, method_name(sf_c));
      write_json(sf_c, "sceneflow", to_json(r));
    } else if (seg_cmd->parsed()) {
      seg.gt = seg_c.gt;
      seg.pred = seg_c.pred;
      seg.resize = seg_c.resize;
      seg.allow_missing = seg_c.allow_missing;
      seg.rigid_rule = rigid_rule == "gmm" ? MaskRule::gmm : MaskRule::threshold;
      seg.residual_rule = residual_rule == "gmm" ? MaskRule::gmm : MaskRule::threshold;
      seg.residual_flow_rule = residual_flow_rule == "gmm" ? MaskRule::gmm : MaskRule::threshold;
      const auto r = evaluate_segmentation(seg);
      std::cout << seg_table(r);
      write_json(seg_c, "seg", to_json(r));
    } else if (pose_cmd->parsed()) {
      pose.gt_poses = pose_c.gt;
      pose.pred = pose_c.pred;
      const auto r = evaluate_pose(pose);
      std::cout << pose_table(r, method_name(pose_c));
      write_json(pose_c, "pose", to_json(r));
    }
  } catch (const std::exception& e) {
    std::cerr << "epc-eval: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
