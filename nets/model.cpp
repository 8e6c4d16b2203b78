#include "nets/model.hpp"

#include <cmath>

#include "engine/checkpoint.hpp"
#include "engine/error.hpp"
#include "nets/init.hpp"

namespace epc::nets {

using nlohmann::json;

DepthNetConfig ModelConfig::depth() const {
  DepthNetConfig c;
  c.width = depth_width;
  c.height = height;
  c.width_px = width;
  c.min_depth = min_depth;
  c.max_depth = max_depth;
  c.edges = edges;
  return c;
}

MotionNetConfig ModelConfig::motion() const {
  MotionNetConfig c;
  c.width = motion_width;
  c.height = height;
  c.width_px = width;
  c.sources = sources;
  c.mask = mask;
  return c;
}

FlowNetConfig ModelConfig::flow() const {
  FlowNetConfig c;
  c.width = flow_width;
  c.height = height;
  c.width_px = width;
  c.max_displacement = max_displacement;
  return c;
}

settings::Fields fields(ModelConfig& c) {
  using settings::Range;
  return {{"height", &c.height, Range::positive_multiple_of(64), "network input height (PWC-Net's six stride-2 levels)"},
          {"width", &c.width, Range::positive_multiple_of(64), "network input width"},
          {"depth_width", &c.depth_width, Range::left_open(0, 4), "DepthNet's channel multiplier"},
          {"motion_width", &c.motion_width, Range::left_open(0, 4), "MotionNet's channel multiplier"},
          {"flow_width", &c.flow_width, Range::left_open(0, 4), "FlowNet's channel multiplier"},
          {"min_depth", &c.min_depth, Range::above(0), "nearest depth DepthNet outputs (metres; its sigmoid's range)"},
          {"max_depth", &c.max_depth, Range::above(0), "farthest depth DepthNet outputs (metres), finite, above min_depth"},
          {"sources", &c.sources, Range::closed(1, 4), "MotionNet's sources (t-1, t+1)"},
          {"edges", &c.edges, Range::any(), "DepthNet's edge decoder"},
          {"mask", &c.mask, Range::any(), "MotionNet's mask decoder"},
          {"max_displacement", &c.max_displacement, Range::closed(1, 8), "PWC-Net's cost volume reach (pixels)"}};
}

void ModelConfig::validate() const {
  ModelConfig c = *this;  // the field list binds mutable members
  if (const std::string p = settings::out_of_range(fields(c)); !p.empty()) throw Error("model config: " + p);
  if (!(max_depth > min_depth && std::isfinite(max_depth)))
    throw Error("model config: depth range [" + std::to_string(min_depth) + ", " + std::to_string(max_depth) +
                "] must have 0 < min_depth < max_depth < inf");
}

json to_json(const ModelConfig& c) {
  ModelConfig copy = c;
  return settings::write(fields(copy));
}

ModelConfig model_config_from_json(const json& j) {
  ModelConfig c;
  settings::read(j, fields(c), {"model config"});
  c.validate();
  return c;
}

ModelConfig read_model_config(const std::filesystem::path& checkpoint) {
  const SafeTensors st = read_safetensors(checkpoint);
  const auto it = st.metadata.find(kModelMetadataKey);
  if (it == st.metadata.end())
    throw Error("checkpoint " + checkpoint.string() + ": no model configuration (metadata '" + kModelMetadataKey +
                "'); it was not written by epc-train");
  try {
    return model_config_from_json(json::parse(it->second));
  } catch (const json::exception& e) {
    throw Error("checkpoint " + checkpoint.string() + ": malformed model configuration: " + e.what());
  } catch (const Error& e) {
    throw Error("checkpoint " + checkpoint.string() + ": " + e.what());
  }
}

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
  if (!(stored == config_))
    throw Error("checkpoint " + file.string() + ": its model " + to_json(stored).dump() +
                " does not match the configured model " + to_json(config_).dump() + " (input size aside)");
  return load_checkpoint(file, {{&geometry_, geometry_adam, "geometry"}, {&flow_params_, flow_adam, "flow"}});
}

}  // namespace epc::nets
