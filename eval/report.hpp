#pragma once
// The paper-style tables epc-eval prints and the JSON it writes (docs/eval.md has the
// layout). Tables: depth as the paper's Table 1 (errors, lower is better | accuracies, higher
// is better), scene flow as Table 2/3 (outlier % for bg, fg, all), segmentation as Table 4,
// pose as Table 5 (ATE mean +- std). Rates and accuracies are printed in percent where the
// paper does (scene flow), as fractions otherwise (depth accuracies, segmentation).
#include <string>

#include <nlohmann/json.hpp>

#include "eval/protocols.hpp"

namespace epc::eval {

std::string depth_table(const DepthReport& r, const std::string& method);
std::string scene_flow_table(const SceneFlowReport& r, const std::string& method);
std::string seg_table(const SegReport& r);
std::string pose_table(const PoseReport& r, const std::string& method);

nlohmann::json to_json(const DepthMetrics& m);
nlohmann::json to_json(const DepthReport& r);
nlohmann::json to_json(const SceneFlowReport& r);
nlohmann::json to_json(const SegReport& r);
nlohmann::json to_json(const PoseReport& r);

}  // namespace epc::eval
