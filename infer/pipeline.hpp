#pragma once
// The inference pipeline: a checkpoint's networks built at the inference size, their graphs
// recorded once (graphs.hpp) and replayed per batch of frames, a loader thread that decodes and
// resizes the next frames and a writer thread that encodes the outputs while the device works.
// Frames run in input order; a frame with a successor in its sequence gets the pair outputs.
#include <cstddef>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/context.hpp"
#include "infer/frame_outputs.hpp"
#include "infer/inputs.hpp"
#include "infer/trajectory.hpp"
#include "nets/model.hpp"

namespace epc::infer {

class DepthGraph;
class InferenceNets;
class PairGraph;

struct PipelineOptions {
  std::filesystem::path out;
  int width = 0, height = 0;  // inference size (multiples of 64); 0 = the checkpoint's training size
  int batch = 1;              // frames per replay of each graph
  bool depth_only = false;    // depth, depth_color, disp (and clouds) only: no flow / motion graph
  OutputOptions outputs;
  CameraOverride camera;
  int writers = 2;            // threads encoding the outputs beside the device work
  int png_level = 1;          // zlib level of the PNGs (the decoded values do not depend on it)
  bool progress = true;       // progress on stdout
  bool profile = false;       // time every dispatch of the graphs (Pipeline::profile_report)
};

struct FrameRecord {
  std::string key, source, sequence;
  std::vector<std::string> outputs;  // relative to the output folder
  double ms = 0;                     // its share of the device batches + its own output writing
  std::optional<Eigen::Isometry3d> pose;            // camera-to-world (its line of poses.txt)
  std::optional<Eigen::Isometry3d> motion_to_next;  // T_t->t+1
  bool trajectory_start = false;     // pose restarts at identity here (new sequence or gap)
};

struct RunSummary {
  std::vector<FrameRecord> frames;  // emitted frames, in input order
  double seconds = 0;               // wall time of run()
  double ms_per_frame = 0;          // seconds / frames
  double depth_ms_per_frame = 0, pair_ms_per_frame = 0, write_ms_per_frame = 0;
  size_t depth_replays = 0, pair_replays = 0;
  size_t graphs_recorded = 0;
};

class Pipeline {
 public:
  // Reads the model configuration from the checkpoint, builds the networks at the inference
  // size, loads the weights (Error naming the file and what does not match) and records the
  // graphs.
  Pipeline(Context& ctx, const std::filesystem::path& checkpoint, PipelineOptions options);
  ~Pipeline();
  Pipeline(const Pipeline&) = delete;
  Pipeline& operator=(const Pipeline&) = delete;

  const nets::ModelConfig& config() const;
  size_t graphs_recorded() const { return graphs_recorded_; }

  // Processes every frame; writes the outputs, poses.txt (unless depth_only) and summary.json.
  RunSummary run(const Inputs& inputs);

  nlohmann::json summary_json(const RunSummary& summary, const Inputs& inputs) const;

  // With options.profile: the per-op tables of the last replay of each graph.
  std::string profile_report() const;

 private:
  Context& ctx_;
  std::filesystem::path checkpoint_;
  PipelineOptions options_;
  std::unique_ptr<nets::Model> model_;
  std::unique_ptr<InferenceNets> nets_;
  std::unique_ptr<DepthGraph> depth_graph_;
  std::unique_ptr<PairGraph> pair_graph_;
  size_t graphs_recorded_ = 0;
};

}  // namespace epc::infer
