#include "train/config.hpp"

#include <algorithm>

#include "engine/error.hpp"
#include "train/yaml_config.hpp"

namespace epc::train {
namespace {

using nlohmann::json;
using settings::Fields;
using settings::Range;

Fields fields(StageConfig& c) {
  return {{"steps", &c.steps, Range::at_least(0), "steps of the stage; 0 switches it off"},
          {"lr", &c.lr, Range::open(0, 1), "Adam learning rate"},
          {"batch", &c.batch, Range::at_least(1),
           "batch of one rank's micro-batch; the global batch is ranks x grad_accumulation x batch"},
          {"lr_decay", &c.lr_decay, Range::left_open(0, 1),
           "the learning rate at the stage's last step, as a fraction of lr (linear decay)"}};
}

Fields fields(DataConfig& c) {
  return {{"format", &c.format, Range::strings({"kitti_raw"}), "the KITTI raw layout (epc-synth writes it)"},
          {"split", &c.split, Range::any(), "split file relative to --data; empty: every drive not held out"},
          {"val_drives", &c.val_drives, Range::any(), "held-out drives (`<date>/<drive>_sync`) for validation"},
          {"val_frames", &c.val_frames, Range::any(), "validation frames, evenly spaced over the held-out drives"},
          {"augment", &c.augment, Range::any(),
           "flip + colour jitter (networks see the jittered images, losses the plain ones)"},
          {"threads", &c.threads, Range::at_least(0), "loader threads"},
          {"thread_nice", &c.thread_nice, Range::closed(0, 19),
           "the loader threads' nice value (Linux): 19 leaves the cores to a CPU device's threads first; 0: the process's"}};
}

Fields fields(LossConfig& c) {
  return {{"vs", &c.vs, Range::any(), "lambda_vs: view synthesis L_vs (the paper's weights, EPC sec. 4.1)"},
          {"beta", &c.beta, Range::any(), "beta: the SSIM term's weight in eq. 4"},
          {"dne", &c.dne, Range::any(), "lambda_dne: depth-normal consistency L_dne"},
          {"st", &c.st, Range::any(), "lambda_st: 3-D motion L_st (hmp stage)"},
          {"ms", &c.ms, Range::any(), "lambda_ms: motion smoothness L_ms (hmp stage)"},
          {"vis", &c.vis, Range::any(), "lambda_vis: the mask's regulariser L_vis (hmp stage)"},
          {"edge_alpha", &c.edge_alpha, Range::any(), "alpha of kappa = exp(-alpha max E)"},
          {"dne_depth", &c.dne_depth, Range::any(), "inside L_dne: the 3D-ASAP depth-normal term"},
          {"dne_normal", &c.dne_normal, Range::any(), "inside L_dne: normal smoothness"},
          {"dne_edge", &c.dne_edge, Range::any(), "inside L_dne: mean(-log(1 - E)), so that E does not mark everything"},
          {"disparity_smoothness", &c.disparity_smoothness, Range::any(),
           "optional edge-aware smoothness of the mean-normalised disparity"},
          {"scales", &c.scales, Range::closed(1, 4), "view-synthesis scales"},
          {"upsample_scales", &c.upsample_scales, Range::any(),
           "depths upsampled to the input size (monodepth2) instead of each scale at its own resolution"},
          {"min_reprojection", &c.min_reprojection, Range::any(),
           "the temporal sources' errors combined per pixel by their minimum, out-of-view samples left out (monodepth2; ours; not where S is in use)"},
          {"flow_smoothness", &c.flow_smoothness, Range::any(), "flow stage: edge-aware smoothness of F / 20"},
          {"flow_smoothness_order", &c.flow_smoothness_order, Range::closed(1, 2),
           "its order: 1 (first differences) or 2 (second differences, which a planar road's flow keeps small)"},
          {"flow_rigid", &c.flow_rigid, Range::at_least(0),
           "flow stage: weight of the frozen depth and camera motion's rigid flow as the flow's target where it explains I_t as well (ours; 0: off)"},
          {"flow_rigid_margin", &c.flow_rigid_margin, Range::closed(-1, 1),
           "its per-pixel weight ramps from 0 at e_R = e_F + margin to 1 at e_R = e_F + margin - 0.02 (eq. 4 errors of the rigid and the flow warp)"},
          {"flow_rigid_texture", &c.flow_rigid_texture, Range::at_least(0),
           "> 0: that weight is also scaled by 1 - t / this, t = |I_t - its 2x blur| (mean over RGB): the target acts where the photometric term sees no texture"},
          {"flow_levels", &c.flow_levels, Range::closed(0, 5),
           "flow stage: PWC-Net's levels 2 .. flow_levels + 1 also scored photometrically at their own resolution"},
          {"explain_moving", &c.explain_moving, Range::any(),
           "hmp stage: pixels S marks are explained by the flow in the temporal L_vs"},
          {"seg", &c.seg, Range::at_least(0), "hmp stage: lambda_seg, S learns the residual-flow label G (ours; 0: off)"},
          {"seg_threshold", &c.seg_threshold, Range::above(0),
           "hmp stage: G = 1 where the residual flow F - F_rigid(D_t, T) exceeds 1.5x this (0 below it; pixels at the input size)"},
          {"seg_label", &c.seg_label, Range::strings({"residual_flow", "rigid_error", "rigid_minus_flow"}),
           "hmp stage: G from the residual flow, the rigid warp's error e_R, or e_R minus the flow warp's e_F (their seg_pool box means over seg_error_threshold)"},
          {"seg_error_threshold", &c.seg_error_threshold, Range::above(0),
           "hmp stage, seg_label rigid_error or rigid_minus_flow: G = 1 where that error exceeds 1.5x this (0 below it; mean L1 over RGB, 0..1)"},
          {"seg_pool", &c.seg_pool, Range::closed(1, 31), "hmp stage: the box (pixels, odd) those errors are averaged over"},
          {"seg_balance", &c.seg_balance, Range::any(),
           "hmp stage: class-balanced L_seg, G weighted 2 (1 - p) and 1 - G 2 p, p = the micro-batch's mean G on the reliable pixels"},
          {"seg_balance_power", &c.seg_balance_power, Range::left_open(0, 1),
           "hmp stage, seg_balance: the weights as 2 (1 - p)^gamma and 2 p^gamma over their sum, gamma this; 1 is HED's balance, smaller ones move toward the plain cross-entropy"}};
}

Fields fields(StepConfig& c) {
  return {{"grad_accumulation", &c.grad_accumulation, Range::at_least(1),
           "micro-batches (each of the stage's batch) per optimizer step, on every rank; gradients summed in order, then averaged"}};
}

Fields fields(ScheduleConfig& c) {
  return {{"log_every", &c.log_every, Range::at_least(1), "steps per log window (metrics.jsonl, progress)"},
          {"checkpoint_every", &c.checkpoint_every, Range::at_least(1), "global steps between checkpoints"},
          {"keep_checkpoints", &c.keep_checkpoints, Range::at_least(1), "the last checkpoints kept"},
          {"validate_every", &c.validate_every, Range::at_least(1), "global steps between validations"},
          {"summary_png", &c.summary_png, Range::any(), "a summary image at each validation"}};
}

// The trainer builds MotionNet with two sources and both decoders; only a checkpoint's model
// JSON records them.
Fields trained_model_fields(nets::ModelConfig& m) {
  Fields f = nets::fields(m);
  std::erase_if(f, [](const settings::Field& x) { return x.key == "sources" || x.key == "edges" || x.key == "mask"; });
  return f;
}

}  // namespace

Fields fields(TrainConfig& c) {
  Fields f{{"name", &c.name, Range::any(), "run name"},
           {"seed", &c.seed, Range::any(), "weights and data order"},
           {"stereo", &c.stereo, Range::any(), "the right image as an extra source with the known pose (eq. 6)"}};
  const auto add = [&f](const char* prefix, Fields inner) {
    for (settings::Field& x : settings::nest(prefix, std::move(inner))) f.push_back(std::move(x));
  };
  add("model", trained_model_fields(c.model));
  add("data", fields(c.data));
  add("stages.depth_motion", fields(c.depth_motion));
  add("stages.flow", fields(c.flow));
  add("stages.hmp", fields(c.hmp_stage));
  add("train", fields(c.train));
  add("loss", fields(c.loss));
  add("schedule", fields(c.schedule));
  return f;
}

TrainConfig config_from_json(const json& j, const settings::Origin& origin) {
  settings::Origin o = origin;
  o.listing = "docs/training.md";
  o.removed = {{"hmp", "a stage is switched off by its steps alone (stages.hmp.steps: 0)"}};
  TrainConfig c;
  settings::read(j, fields(c), o);
  try {
    c.model.validate();  // what is left to check: the depth range, two fields
  } catch (const Error& e) {
    throw Error(o.where(o.lines.count("model.min_depth") ? "model.min_depth" : "model.max_depth") + ": " + e.what());
  }
  return c;
}

json to_json(const TrainConfig& c) {
  TrainConfig copy = c;  // the field list binds mutable members
  return settings::write(fields(copy));
}

TrainConfig read_config(const std::filesystem::path& yaml_file) {
  const YamlDocument doc = read_yaml_config(yaml_file);
  return config_from_json(doc.values, doc.origin);
}

std::string config_reference() {
  TrainConfig defaults;
  return settings::markdown_table(fields(defaults));
}

bool same_config(const std::string& stored, const TrainConfig& c) {
  json j = json::parse(stored, nullptr, false);
  if (j.is_object() && j.contains("hmp")) {
    if (j["hmp"] == false) j["stages"]["hmp"]["steps"] = 0;
    j.erase("hmp");
  }
  if (j.is_object() && !j.contains("train")) j["train"] = {{"grad_accumulation", 1}};
  return j == to_json(c);
}

}  // namespace epc::train
