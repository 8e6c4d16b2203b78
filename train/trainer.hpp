#pragma once
// The EPC training procedure (sec. 3.2, 4.1): the stages of train/stage_spec.hpp in order,
// each a StageGraph replayed over loader batches; logs (metrics.jsonl), progress, checkpoints
// (keep the last K), validation on held-out drives with a visual summary, exact resume, and a
// stop on a non-finite loss. Data-parallel over the ranks of a Communicator, with gradient
// accumulation (every rank runs this same loop on its shard; rank 0 alone writes). The walk
// through one step: docs/training.md.
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <exception>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "dist/communicator.hpp"
#include "engine/context.hpp"
#include "engine/optim.hpp"
#include "nets/model.hpp"
#include "train/checkpoints.hpp"
#include "train/config.hpp"
#include "train/gradient_sync.hpp"
#include "train/progress.hpp"
#include "train/stage_graph.hpp"
#include "train/validation.hpp"

namespace epc::train {

struct TrainOptions {
  std::filesystem::path data_dir, out_dir;
  bool resume = false;
  // Start from these weights (a model.safetensors or a checkpoint; optimizer state not taken)
  // instead of the seeded initialisation; with a stage's steps at 0 that stage is skipped, e.g.
  // an hmp fine-tuning of a model trained elsewhere. Ignored by --resume (the checkpoint wins).
  std::filesystem::path init;
  // Stop after this many steps in all (counted over the stages from the start of training;
  // a later --resume continues). Unset: the whole schedule.
  std::optional<int64_t> max_steps;
  bool quiet = false;  // no progress output (tests)
  // Time every dispatch and write each stage's per-op table (RUN_DIR/profile_<stage>.txt)
  // after its first log window.
  bool profile = false;
  // The ranks of a data-parallel run (dist/communicator.hpp); null: this process alone.
  dist::Communicator* comm = nullptr;
  // Called on every rank after each optimizer step with the global step (tests compare the
  // ranks' weights with it).
  std::function<void(int64_t global_step, nets::Model& model)> after_step;
};

// A failure that every rank of a run learned at the same step, through the step's exchange of
// losses and status (a non-finite loss, or an error on one rank): each rank stops with it and
// exactly one of them, reporter(), prints it.
class RunStopped : public Error {
 public:
  RunStopped(const std::string& what, bool reporter) : Error(what), reporter_(reporter) {}
  bool reporter() const { return reporter_; }

 private:
  bool reporter_;
};

struct TrainResult {
  int64_t steps_done = 0;         // global steps completed, including those before a resume
  bool finished = false;          // every stage completed
  std::filesystem::path last_checkpoint;
  double first_loss = 0, last_loss = 0;  // of the last stage run in this call (means of the first / last log window)
};

class Trainer {
 public:
  Trainer(Context& ctx, const TrainConfig& config, const TrainOptions& options);
  ~Trainer();
  TrainResult run();  // every stage from where the run stands

 private:
  // The loss terms averaged over one log window.
  struct Window {
    int64_t steps = 0;
    StepLosses sum;
    double allreduce_s = 0, sync_s = 0;  // gradient sum over ranks, and its host side (GradientSync)
    std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
  };
  bool run_stage(const StageSpec& spec);  // false: stopped at options.max_steps
  // One optimizer step: grad_accumulation micro-batches on every rank, the exchange of losses
  // and status, the gradient sum, Adam. Returns the losses averaged over micro-batches and ranks.
  StepLosses step(StageGraph& graph, data::Loader& loader, GradientSync& sync, int64_t step, int64_t steps);
  // This rank's micro-batches: their summed losses and gradients; the status of step().
  double micro_batches(StageGraph& graph, data::Loader& loader, GradientSync& sync, std::span<double> losses,
                       std::exception_ptr& error);
  void log(const StageGraph& graph, int64_t step, int64_t steps, Window& window);
  void checkpoint(const StageSpec& spec, int64_t stage_step, const data::LoaderState& loader);
  void validate(const StageSpec& spec);
  void write_metrics(const nlohmann::json& line);  // one line of metrics.jsonl, flushed
  Adam& optimizer(ParamGroup group) { return group == ParamGroup::Flow ? flow_adam_ : geometry_adam_; }
  bool out_of_steps() const { return options_.max_steps && global_ >= *options_.max_steps; }
  bool writer() const { return comm_.root(); }  // rank 0 writes the run folder

  Context& ctx_;
  const TrainConfig& config_;
  const TrainOptions& options_;
  dist::LocalCommunicator local_;
  dist::Communicator& comm_;
  TrainData data_;
  nets::Model model_;
  Adam geometry_adam_, flow_adam_;
  Checkpoints checkpoints_;
  RunPosition start_;   // where this call starts (a resumed position, or the beginning)
  int64_t global_ = 0;  // steps done in all
  std::ofstream log_;
  Progress progress_;
  std::unique_ptr<Validator> validator_;  // rank 0 only
  data::Batch batch_;  // the last batch (its buffers are reused)
  TrainResult result_;
  bool first_window_ = true;
  double rate_ = 0;  // steps per second of the last window
};

// Trainer(ctx, config, options).run().
TrainResult train(Context& ctx, const TrainConfig& config, const TrainOptions& options);

}  // namespace epc::train
