#pragma once
// The EPC training procedure (sec. 3.2, 4.1): the depth-and-motion stage, the flow stage and
// the HMP stage in order, each a StageGraph replayed over loader batches; logs
// (metrics.jsonl), progress, checkpoints (keep the last K), validation with the depth metrics
// on held-out drives and a visual summary, exact resume, and a stop on a non-finite loss.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>

#include "engine/context.hpp"
#include "train/config.hpp"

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
};

struct TrainResult {
  int64_t steps_done = 0;         // global steps completed, including those before a resume
  bool finished = false;          // every stage completed
  std::filesystem::path last_checkpoint;
  double first_loss = 0, last_loss = 0;  // of the last stage run in this call (means of the first / last log window)
};

TrainResult train(Context& ctx, const TrainConfig& config, const TrainOptions& options);

// Checkpoints of a run, oldest first ("checkpoints/step_NNNNNNNN.safetensors").
std::vector<std::filesystem::path> list_checkpoints(const std::filesystem::path& out_dir);

}  // namespace epc::train
