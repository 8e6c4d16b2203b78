#pragma once
// The checkpoints of a run folder: RUN/checkpoints/step_NNNNNNNN.safetensors, the last K kept,
// each with the model, both optimizers, where the run stands (the position below) and its
// number of ranks, so that --resume continues bit for bit. Each file is written atomically
// (engine/atomic_file.hpp): a process killed or a disk full while writing leaves the last one
// intact, and the temporaries of a killed write are removed when the run folder is opened again.
#include <cstdint>
#include <deque>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "data/loader.hpp"
#include "engine/optim.hpp"
#include "nets/model.hpp"
#include "train/config.hpp"
#include "train/stage_spec.hpp"

namespace epc::train {

// Checkpoints of a run, oldest first.
std::vector<std::filesystem::path> list_checkpoints(const std::filesystem::path& out_dir);

// Where a run stands: the stage, the steps done in it and in all, and the stage's loader.
struct RunPosition {
  int stage = 0;
  int64_t stage_step = 0, global_step = 0;
  data::LoaderState loader;
};

class Checkpoints {
 public:
  // The configuration the run trains with and its number of ranks: stored in every checkpoint,
  // compared on resume. Only the `writer` (rank 0) writes; the other ranks keep track of the
  // names it writes.
  // The writer holds a lock on the folder (RUN/checkpoints/.lock) while it lives: a second
  // process training into the same folder is an error.
  Checkpoints(const std::filesystem::path& out_dir, const TrainConfig& config, int ranks = 1, bool writer = true);
  ~Checkpoints();
  Checkpoints(const Checkpoints&) = delete;
  Checkpoints& operator=(const Checkpoints&) = delete;
  // Writes the checkpoint of `at` and removes the oldest beyond `keep`; returns its file. An
  // Error naming the file if it cannot be written (the earlier checkpoints are untouched).
  std::filesystem::path save(nets::Model& model, Adam& geometry, Adam& flow, const RunPosition& at);
  // Loads the newest checkpoint into the model and optimizers and returns its position; an
  // Error if there is none, or it was written with another configuration or number of ranks.
  RunPosition resume(nets::Model& model, Adam& geometry, Adam& flow);
  bool any() const { return !kept_.empty(); }
  const std::string& config_text() const { return config_text_; }  // to_json(config).dump()
  const std::filesystem::path& last() const { return last_; }  // empty before the first save
  int64_t last_saved_step() const { return last_step_; }

 private:
  std::filesystem::path dir_;
  const TrainConfig& config_;
  std::string config_text_;
  int ranks_;
  bool writer_;
  int keep_;
  std::deque<std::filesystem::path> kept_;
  std::filesystem::path last_;
  int64_t last_step_ = -1;
  int lock_fd_ = -1;
};

}  // namespace epc::train
