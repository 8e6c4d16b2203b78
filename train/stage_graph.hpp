#pragma once
// One training step of one stage as two recorded Graphs, each recorded once and replayed with
// each new batch: the gradients (inputs -> networks -> losses -> backward, which writes the
// trained set's gradient buckets) and the update (Adam). Between the two the trainer may sum
// gradients over micro-batches and ranks (train/gradient_sync.hpp). What each
// stage reads and trains: train/stage_spec.hpp; the losses: train/losses.hpp.
//   depth_motion: DepthNet + MotionNet, L_vs (eq. 4, 4 scales, temporal sources and, with
//                 stereo, the right image with the known pose both ways: eq. 6) + L_dne.
//   flow:         PWC-Net alone, occlusion-aware photometric loss both ways + smoothness.
//   hmp:          DepthNet + MotionNet with the frozen FlowNet through the HMP: L_st, L_ms,
//                 L_vis (eq. 3) plus L_vs and L_dne of D_t and D_t+1 (eq. 5, 6).
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "data/loader.hpp"
#include "engine/graph.hpp"
#include "engine/optim.hpp"
#include "nets/model.hpp"
#include "train/config.hpp"
#include "train/stage_spec.hpp"

namespace epc::train {

// The parameters of a group in the model.
ParameterSet& parameters(nets::Model& model, ParamGroup group);

struct StageGraphOptions {
  bool profile = false;  // timestamp every dispatch (profile() after a run)
};

// The loss of one step: the weighted total that is trained, and every term unweighted (the
// terms of the log and the progress line, in recording order).
struct StepLosses {
  float total = 0;
  std::vector<std::pair<std::string, float>> terms;
};

class StageGraph {
 public:
  // Records the step. `adam` updates the parameters the stage trains (spec.trains); the other
  // set is a constant of this graph. Tensors larger than one storage binding (PWC-Net's dense
  // concatenations at 832x256 on lavapipe) go through the convolutions in batch slices.
  StageGraph(Context& ctx, nets::Model& model, const TrainConfig& config, const StageSpec& spec, Adam& adam,
             StageGraphOptions options = {});
  ~StageGraph();

  void set_batch(const data::Batch& batch);
  void run_gradients();  // forward and backward of the batch set last: losses() and the gradient buckets
  void run_update();     // Adam on the gradient buckets
  void run() { run_gradients(); run_update(); }  // one optimizer step on one batch
  StepLosses losses();   // of the last run_gradients()
  std::vector<std::string> term_names() const;  // of losses().terms, in order
  const StageSpec& spec() const { return spec_; }
  // Per-op times of the last run of both graphs, slowest first (needs options.profile).
  std::vector<OpProfile> profile() const;
  // How the step's own tensors were placed (memory reuse), once it has run.
  const GraphMemory& memory() const { return g_.memory(); }

 private:
  struct Inputs;
  void record_inputs();
  void record_depth_motion();
  void record_flow();
  void record_hmp();
  void add_term(const std::string& name, const Tensor& value, float weight);  // trained and logged
  void log_term(const std::string& name, const Tensor& value);               // logged only
  Tensor dne_term(const Tensor& depth, const Tensor& edges, const std::string& tag);

  nets::Model& model_;
  const TrainConfig& config_;
  const StageSpec& spec_;
  Graph g_, update_;
  int batch_ = 0;
  bool stereo_ = false;
  bool reads_prev_ = false;  // I_t-1 is an input (MotionNet runs in this stage)
  std::unique_ptr<Inputs> in_;
  std::vector<std::pair<std::string, Tensor>> terms_;
  Tensor total_;
  std::vector<float> stereo_pose_host_, stereo_pose_inv_host_, k_scale_host_, pair_host_;
};

}  // namespace epc::train
