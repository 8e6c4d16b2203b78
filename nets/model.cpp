#include "nets/model.hpp"

#include "engine/checkpoint.hpp"
#include "engine/error.hpp"
#include "nets/init.hpp"

namespace epc::nets {

using nlohmann::json;

Model::Model(Context& ctx, const ModelConfig& config) : config_(config), geometry_(ctx), flow_params_(ctx) {
  config_.validate();
  depth_ = std::make_unique<DepthNet>(geometry_, config_.depth());
  motion_ = std::make_unique<MotionNet>(geometry_, config_.motion());
  flow_ = std::make_unique<FlowNet>(flow_params_, config_.flow());
  geometry_.materialize();
  flow_params_.materialize();
}

void Model::init(uint64_t seed) {
  init_parameters(geometry_, seed);
  init_parameters(flow_params_, seed);
}

void Model::save(const std::filesystem::path& file, const std::map<std::string, std::string>& metadata,
                 Adam* geometry_adam, Adam* flow_adam) {
  auto meta = metadata;
  meta[kModelMetadataKey] = to_json(config_).dump();
  save_checkpoint(file, {{&geometry_, geometry_adam, "geometry"}, {&flow_params_, flow_adam, "flow"}}, meta);
}

std::map<std::string, std::string> Model::load(const std::filesystem::path& file, Adam* geometry_adam,
                                               Adam* flow_adam) {
  ModelConfig stored = read_model_config(file);
  stored.height = config_.height;  // the weights do not depend on the input size
  stored.width = config_.width;
  stored.pose_scale_search = config_.pose_scale_search;  // nor on how the pose's length is chosen
  if (!(stored == config_))
    throw Error("checkpoint " + file.string() + ": its model " + to_json(stored).dump() +
                " does not match the configured model " + to_json(config_).dump() + " (input size aside)");
  return load_checkpoint(file, {{&geometry_, geometry_adam, "geometry"}, {&flow_params_, flow_adam, "flow"}});
}

}  // namespace epc::nets
