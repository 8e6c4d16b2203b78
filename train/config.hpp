#pragma once
// Training configuration: every setting of epc-train with its default, read strictly from a
// YAML file (train/yaml_config.hpp): an unknown key, a value of the wrong type or out of range
// is an Error naming the file, the line and the key. One field list (config.cpp) gives the
// reader, the JSON and the reference table of docs/training.md (epc-train --config-reference).
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/settings.hpp"
#include "nets/model.hpp"

namespace epc::train {

struct StageConfig {
  int64_t steps = 0;      // 0 = the stage is skipped (the one way to switch a stage off)
  float lr = 2e-3f;       // Adam learning rate
  int batch = 4;
  float lr_decay = 1.0f;  // the learning rate at the stage's last step, as a fraction (linear decay)
};

// Loss weights (EPC sec. 3.2, 4.1: lambda_st 0.5, lambda_ms 0.25, lambda_vis 0.8, lambda_dne 0.2,
// lambda_vs 1.0, beta 0.5) and the choices the paper leaves to its sources.
struct LossConfig {
  float vs = 1.0f, beta = 0.5f, dne = 0.2f, st = 0.5f, ms = 0.25f, vis = 0.8f;
  float edge_alpha = 10.0f;   // kappa = exp(-alpha max(E(p), E(n)))
  float dne_depth = 1.0f, dne_normal = 1.0f, dne_edge = 0.1f;  // inside L_dne
  float disparity_smoothness = 0.0f;  // optional edge-aware smoothness of the mean-normalised disparity
  int scales = 4;                     // view-synthesis scales
  // false: each scale's loss at its own resolution (images resized, intrinsics scaled: SfMLearner,
  // monodepth); true: depths upsampled to the input size (monodepth2; ~3x the loss cost).
  bool upsample_scales = false;
  // true: the temporal sources' errors combined per pixel by their minimum (monodepth2's
  // per-pixel minimum reprojection; an out-of-view sample does not count) instead of a masked
  // mean per source; where S is in use (hmp stage) the sources stay apart.
  bool min_reprojection = false;
  float flow_smoothness = 0.05f;      // flow stage: edge-aware smoothness of F / 20
  int flow_smoothness_order = 1;      // its order: 1 (first differences) or 2 (second differences)
  // flow stage: weight of the rigid flow of the (frozen) DepthNet and MotionNet as a target of
  // F_t->t+1 where it explains I_t at least as well as the flow (0: off; docs/training.md).
  float flow_rigid = 0.0f;
  float flow_rigid_margin = 0.02f;  // its weight: 0 from e_R = e_F + margin on, 1 below e_R = e_F + margin - 0.02
  float flow_rigid_texture = 0.0f;  // > 0: the weight also falls from 1 on flat image areas to 0 at this much texture
  // flow stage: PWC-Net's levels 2 .. flow_levels + 1 get the photometric term too, each at its
  // own resolution (0: the full-resolution flow alone).
  int flow_levels = 0;
  // hmp stage: pixels the mask S marks as moving are explained by the flow instead of the rigid
  // motion in the temporal view synthesis (docs/training.md, "moving pixels").
  bool explain_moving = true;
  // hmp stage: S learns the residual-flow pseudo-label G = [|F - F_rigid(D_t, T)| > seg_threshold
  // px] by cross-entropy on the reliable pixels, weight seg (ours, docs/training.md "The mask S").
  float seg = 0.0f;
  float seg_threshold = 1.0f;
  // Its label: "residual_flow" (above), "rigid_error": G = [seg_pool x seg_pool mean of the
  // rigid warp's L1 error e_R(D_t, T) > seg_error_threshold], the evidence that needs no flow, or
  // "rigid_minus_flow": the same of e_R - e_F, e_F the flow warp's (where the flow explains
  // I_t and the rigid motion does not).
  std::string seg_label = "residual_flow";
  float seg_error_threshold = 0.03f;
  int seg_pool = 3;
  // Class-balanced cross-entropy (HED's): positives weighted 2 (1 - p), negatives 2 p, p the
  // micro-batch's mean label on the reliable pixels, so a rare label can lift S past 0.5.
  bool seg_balance = false;
  float seg_balance_power = 1.0f;  // gamma of the balance weights (1 - p)^gamma, p^gamma; 1: HED's
};

struct DataConfig {
  std::string format = "kitti_raw";    // kitti_raw (KITTI raw layout; epc-synth writes it)
  std::string split;                   // split file relative to --data; empty: every drive
  std::vector<std::string> val_drives; // "<date>/<drive>_sync" held out for validation
  int val_frames = 16;                 // validation frames (evenly spaced over the held-out drives)
  bool augment = true;
  int threads = 2;
  int thread_nice = 19;  // the loader threads' nice value (data/loader.hpp)
};

struct ScheduleConfig {
  int64_t log_every = 10;
  int64_t checkpoint_every = 200;
  int keep_checkpoints = 3;
  int64_t validate_every = 200;
  bool summary_png = true;
};

// How one optimizer step is formed (docs/training.md, "Data-parallel training").
struct StepConfig {
  // Micro-batches of the stage's batch per optimizer step (on every rank): their gradients are
  // summed in order and averaged, as N ranks' are.
  int grad_accumulation = 1;
};

struct TrainConfig {
  std::string name = "epc";
  uint64_t seed = 1;
  nets::ModelConfig model;
  bool stereo = true;  // the right image as an extra source with the known pose (eq. 6)
  DataConfig data;
  StageConfig depth_motion{300, 2e-3f, 4, 1.0f}, flow{300, 1e-4f, 4, 1.0f}, hmp_stage{200, 2e-4f, 4, 1.0f};
  StepConfig train;
  LossConfig loss;
  ScheduleConfig schedule;
};

// Every setting of c with its range and meaning (the keys of the config file, dotted).
settings::Fields fields(TrainConfig& c);
nlohmann::json to_json(const TrainConfig& c);
// Strict: unknown keys, wrong types and values out of range are Errors naming the key, and
// where `origin` knows it, the file and line.
TrainConfig config_from_json(const nlohmann::json& j, const settings::Origin& origin = {"config"});
TrainConfig read_config(const std::filesystem::path& yaml_file);
// The reference table of docs/training.md: every key, its default, range and meaning (Markdown).
std::string config_reference();
// Whether `stored` (to_json(...).dump() of a checkpoint's run) is c. Also reads the configs
// stored before the top-level `hmp` switch went (`hmp: false` was `stages.hmp.steps: 0`) and
// before `train.grad_accumulation` existed (it was 1).
bool same_config(const std::string& stored, const TrainConfig& c);

}  // namespace epc::train
