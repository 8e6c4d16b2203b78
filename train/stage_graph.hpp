#pragma once
// One training step of one stage as a recorded Graph (inputs -> networks -> losses ->
// backward -> Adam), recorded once and replayed with each new batch (DESIGN.md). The loss
// definitions, with their sources and the deviations from the paper: docs/training.md.
//   DepthMotion: DepthNet + MotionNet, L_vs (eq. 4, 4 scales, temporal sources and, with
//                stereo, the right image with the known pose both ways: eq. 6) + L_dne.
//   Flow:        PWC-Net alone, occlusion-aware: photometric + SSIM on visible pixels (V from
//                the range map of the opposite flow), both directions, edge-aware smoothness.
//   Hmp:         DepthNet + MotionNet with the frozen FlowNet through the HMP: L_st, L_ms,
//                L_vis (eq. 3) plus L_vs and L_dne of D_t and D_s (eq. 5, 6).
#include <string>
#include <utility>
#include <vector>

#include "data/loader.hpp"
#include "engine/graph.hpp"
#include "engine/optim.hpp"
#include "nets/model.hpp"
#include "train/config.hpp"

namespace epc::train {

enum class Stage { DepthMotion = 0, Flow = 1, Hmp = 2 };
const char* stage_name(Stage s);  // "depth_motion", "flow", "hmp"

// The stage's schedule (steps, lr, batch) in the config.
const StageConfig& stage_config(const TrainConfig& c, Stage s);

// What the loader must provide for a stage.
data::LoaderOptions loader_options(const TrainConfig& c, Stage s);

class StageGraph {
 public:
  // Records the step. `adam` updates the stage's parameter set (geometry for DepthMotion and
  // Hmp, flow for Flow); the other set is read only. The flow and hmp stages run the two flow
  // directions (and D_t, D_s) as one batch of 2N, which halves the dispatches; tensors that
  // this makes larger than one storage binding (PWC-Net's dense concatenations at 832x256 on
  // lavapipe) go through the convolutions in batch slices (engine/ops/conv2d.cpp).
  StageGraph(Context& ctx, nets::Model& model, const TrainConfig& config, Stage stage, Adam& adam,
             bool profile = false);
  ~StageGraph();

  void set_batch(const data::Batch& batch);
  void run();
  // The scalar loss terms of the last run: "loss" (the weighted total) first, then each term.
  std::vector<std::pair<std::string, float>> terms();
  Stage stage() const { return stage_; }
  // Per-op times of the last run, slowest first (needs profile = true).
  std::vector<OpProfile> profile() const;
  // How the step's own tensors were placed (memory reuse), once it has run.
  const GraphMemory& memory() const { return g_.memory(); }

 private:
  struct Inputs;
  void record_depth_motion(const Inputs& in);
  void record_flow(const Inputs& in);
  void record_hmp(const Inputs& in);
  // The hmp stage's moving-pixel explanation of the source t+1: mask S_t and flow F_t->t+1
  // (full resolution); undefined tensors: every pixel rigid.
  struct Moving {
    Tensor mask, flow;
  };
  // Sum over sources of the masked photometric loss, averaged over scales; returns the term.
  Tensor view_synthesis(const Inputs& in, const std::vector<Tensor>& depth_scales,
                        const std::vector<Tensor>& poses, const Moving& moving = {});
  std::pair<Tensor, Tensor> both_flows(const Inputs& in);  // F_t->s, F_s->t
  Tensor dne(const Tensor& depth, const Tensor& edges, const Tensor& K, const std::string& tag);
  void add_term(const std::string& name, const Tensor& value, float weight);

  nets::Model& model_;
  const TrainConfig& config_;
  Stage stage_;
  Graph g_;
  int batch_ = 0;
  bool stereo_ = false;
  std::unique_ptr<Inputs> in_;
  std::vector<std::pair<std::string, Tensor>> terms_;
  Tensor total_;
  std::vector<float> stereo_pose_host_, stereo_pose_inv_host_, k_scale_host_, pair_host_;
};

}  // namespace epc::train
