#include "nets/model.hpp"

#include <cmath>
#include <set>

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

void ModelConfig::validate() const {
  auto fail = [](const std::string& what) { throw Error("model config: " + what); };
  if (height < 64 || width < 64 || height % 64 != 0 || width % 64 != 0)
    fail("input size " + std::to_string(width) + "x" + std::to_string(height) +
         " must be positive multiples of 64 (PWC-Net's six stride-2 levels)");
  for (const auto& [name, w] : {std::pair{"depth_width", depth_width}, std::pair{"motion_width", motion_width},
                                std::pair{"flow_width", flow_width}})
    if (!(w > 0.0 && w <= 4.0)) fail(std::string(name) + " " + std::to_string(w) + " must be in (0, 4]");
  if (!(min_depth > 0.0f && max_depth > min_depth && std::isfinite(max_depth)))
    fail("depth range [" + std::to_string(min_depth) + ", " + std::to_string(max_depth) +
         "] must have 0 < min_depth < max_depth < inf");
  if (sources < 1 || sources > 4) fail("sources " + std::to_string(sources) + " must be 1..4");
  if (max_displacement < 1 || max_displacement > 8)
    fail("max_displacement " + std::to_string(max_displacement) + " must be 1..8");
}

json to_json(const ModelConfig& c) {
  return {{"height", c.height},           {"width", c.width},         {"depth_width", c.depth_width},
          {"motion_width", c.motion_width}, {"flow_width", c.flow_width}, {"min_depth", c.min_depth},
          {"max_depth", c.max_depth},     {"sources", c.sources},     {"edges", c.edges},
          {"mask", c.mask},               {"max_displacement", c.max_displacement}};
}

ModelConfig model_config_from_json(const json& j) {
  if (!j.is_object()) throw Error("model config: expected a JSON object, got " + std::string(j.type_name()));
  ModelConfig c;
  const std::set<std::string> known{"height", "width",   "depth_width", "motion_width", "flow_width",      "min_depth",
                                    "max_depth", "sources", "edges",     "mask",         "max_displacement"};
  for (const auto& [key, value] : j.items())
    if (!known.count(key)) throw Error("model config: unknown key '" + key + "'");
  auto number = [&](const char* key, auto& out) {
    if (!j.contains(key)) return;
    const json& v = j.at(key);
    using T = std::decay_t<decltype(out)>;
    if constexpr (std::is_integral_v<T>) {
      if (!v.is_number_integer()) throw Error(std::string("model config: '") + key + "' must be an integer");
    } else if (!v.is_number()) {
      throw Error(std::string("model config: '") + key + "' must be a number");
    }
    out = v.get<T>();
  };
  auto flag = [&](const char* key, bool& out) {
    if (!j.contains(key)) return;
    if (!j.at(key).is_boolean()) throw Error(std::string("model config: '") + key + "' must be true or false");
    out = j.at(key).get<bool>();
  };
  number("height", c.height);
  number("width", c.width);
  number("depth_width", c.depth_width);
  number("motion_width", c.motion_width);
  number("flow_width", c.flow_width);
  number("min_depth", c.min_depth);
  number("max_depth", c.max_depth);
  number("sources", c.sources);
  number("max_displacement", c.max_displacement);
  flag("edges", c.edges);
  flag("mask", c.mask);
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
