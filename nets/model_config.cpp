// ModelConfig (nets/model.hpp): its field list, checks, JSON and the reader of a checkpoint's
// model configuration. Host-only, apart from the networks in model.cpp, so that the config
// readers link without the engine's device code (the fuzz build, fuzz/).
#include <cmath>

#include "engine/checkpoint.hpp"
#include "engine/error.hpp"
#include "nets/model.hpp"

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
  c.translation_scale = pose_translation_scale;
  c.translation_search = pose_scale_search;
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
          {"max_displacement", &c.max_displacement, Range::closed(1, 8), "PWC-Net's cost volume reach (pixels)"},
          {"pose_translation_scale", &c.pose_translation_scale, Range::above(0),
           "MotionNet's translation per unit of its pose outputs (metres; SfMLearner's 0.01 is too small to reach metric motion)"},
          {"pose_scale_search", &c.pose_scale_search, Range::closed(0, 64),
           "> 1: the pair's translation length is the one of this many candidates over [1/2, 2] x MotionNet's whose rigid warp "
           "matches I_t best (ours; 0: MotionNet's own)"}};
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
  // Checkpoints from before the key: MotionNet scaled its translation by SfMLearner's 0.01.
  if (j.is_object() && !j.contains("pose_translation_scale")) c.pose_translation_scale = 0.01f;
  // And from before this one: MotionNet's translation as it came.
  if (j.is_object() && !j.contains("pose_scale_search")) c.pose_scale_search = 0;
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
    throw Error("checkpoint " + checkpoint.string() + ": malformed model configuration: " + printable(e.what()));
  } catch (const Error& e) {
    throw Error("checkpoint " + checkpoint.string() + ": " + e.what());
  }
}

}  // namespace epc::nets
