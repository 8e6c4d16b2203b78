#pragma once
// The EPC model: DepthNet, MotionNet and FlowNet under one configuration, and the checkpoint
// layout shared by epc-train (writes), epc-infer and epc-eval (read).
//
// Two parameter sets, because the stages train different groups (EPC sec. 4.1): depth +
// motion are trained together (stages 1 and 3), the flow network on its own (stage 2) and
// frozen afterwards; each set has its own Adam. A checkpoint is one safetensors file holding
// both sets (tensor names "depth.*", "motion.*", "flow.*", optimizer entries "adam.geometry.*"
// and "adam.flow.*") and the model configuration as JSON in the metadata key "epc.model", so
// a reader can rebuild the networks before loading the weights.
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "engine/optim.hpp"
#include "engine/parameters.hpp"
#include "engine/settings.hpp"
#include "nets/depth_net.hpp"
#include "nets/flow_net.hpp"
#include "nets/motion_net.hpp"

namespace epc::nets {

struct ModelConfig {
  int64_t height = 256, width = 832;  // network input size (multiples of 64: PWC-Net); the paper's
  double depth_width = 1.0, motion_width = 1.0, flow_width = 1.0;  // channel multipliers
  float min_depth = 0.1f, max_depth = 100.0f;  // depth range of the sigmoid outputs (metres)
  int sources = 2;                              // MotionNet sources (t-1, t+1)
  bool edges = true;                            // DepthNet's edge decoder
  bool mask = true;                             // MotionNet's mask decoder
  int max_displacement = 4;                     // PWC-Net cost volume
  // MotionNet's translation output scale (metres per unit); a checkpoint without the key is 0.01.
  float pose_translation_scale = 0.01f;
  // Candidate translation lengths the rigid warp's error chooses from (hmp/translation_search.hpp;
  // 0: MotionNet's own). A checkpoint without the key is 0.
  int pose_scale_search = 0;

  DepthNetConfig depth() const;
  MotionNetConfig motion() const;
  FlowNetConfig flow() const;
  // Throws an Error naming the field on sizes, widths or ranges the networks cannot take.
  void validate() const;
  bool operator==(const ModelConfig&) const = default;
};

// Every field of c, with its range and meaning: the one list behind the JSON below and the
// training config's `model` section (train/config.hpp).
settings::Fields fields(ModelConfig& c);
nlohmann::json to_json(const ModelConfig& c);
// Strict: every key must be known, of the right type and in range (an Error names the key).
ModelConfig model_config_from_json(const nlohmann::json& j);

constexpr const char* kModelMetadataKey = "epc.model";

// The configuration stored in a checkpoint (Error when the file has none or it is malformed).
ModelConfig read_model_config(const std::filesystem::path& checkpoint);

class Model {
 public:
  // Builds the networks at config's input size and materialises both parameter sets
  // (uninitialised: call init() or load()).
  Model(Context& ctx, const ModelConfig& config);

  const ModelConfig& config() const { return config_; }
  const DepthNet& depth() const { return *depth_; }
  const MotionNet& motion() const { return *motion_; }
  const FlowNet& flow() const { return *flow_; }
  ParameterSet& geometry_params() { return geometry_; }  // depth.* and motion.*
  ParameterSet& flow_params() { return flow_params_; }   // flow.*
  const ParameterSet& geometry_params() const { return geometry_; }
  const ParameterSet& flow_params() const { return flow_params_; }

  // Seeded He initialisation of both sets (nets/init.hpp).
  void init(uint64_t seed);
  // The model config goes in the metadata under kModelMetadataKey; `metadata` adds the rest.
  void save(const std::filesystem::path& file, const std::map<std::string, std::string>& metadata = {},
            Adam* geometry_adam = nullptr, Adam* flow_adam = nullptr);
  // Checks the file's model config against this model's (widths, depth range, sources,
  // decoders; the input size may differ: the weights do not depend on it), then loads all
  // weights, and the optimizer states when given. Returns the metadata.
  std::map<std::string, std::string> load(const std::filesystem::path& file, Adam* geometry_adam = nullptr,
                                          Adam* flow_adam = nullptr);

 private:
  ModelConfig config_;
  ParameterSet geometry_, flow_params_;
  std::unique_ptr<DepthNet> depth_;
  std::unique_ptr<MotionNet> motion_;
  std::unique_ptr<FlowNet> flow_;
};

}  // namespace epc::nets
