#pragma once
// Validation during training: depth on held-out frames (DepthNet in inference mode, one frame
// per replay of one recorded graph, the prediction resized to the ground truth, the standard
// metrics; median scaling for models trained without stereo), the train-mean baseline on the
// same frames, and the visual summary of one held-out sample (train/summary.hpp; with its
// ground-truth obj_map where epc-synth --raw-motion-gt wrote one).
#include <filesystem>
#include <memory>

#include <nlohmann/json.hpp>

#include "data/datasets.hpp"
#include "data/image_ops.hpp"
#include "data/kitti_io.hpp"
#include "engine/graph.hpp"
#include "eval/depth_metrics.hpp"
#include "nets/model.hpp"
#include "train/config.hpp"

namespace epc::train {

class SummaryWriter;

// The training and held-out sets of a run (val is null without data.val_drives).
struct TrainData {
  std::shared_ptr<data::KittiRawDataset> train, val;
  std::filesystem::path root;
};
TrainData open_train_data(const TrainConfig& c, const std::filesystem::path& root);

class Validator {
 public:
  Validator(Context& ctx, nets::Model& model, const TrainConfig& c, const TrainData& data);
  ~Validator();
  bool active() const { return graph_ != nullptr; }  // there are held-out frames with ground truth
  const nlohmann::json& baseline() const { return baseline_; }  // train-mean metrics; empty without training gt
  nlohmann::json run();  // the depth metrics of the current weights
  void write_summary(const std::filesystem::path& png);

 private:
  struct Frame {
    data::PlanarImage image;
    data::ScalarMap gt;
  };
  eval::DepthEvalOptions options() const;

  const TrainConfig& config_;
  std::vector<Frame> frames_;
  nlohmann::json baseline_;
  std::unique_ptr<SummaryWriter> summary_;
  std::unique_ptr<Graph> graph_;
  Tensor input_, depth_;
};

}  // namespace epc::train
