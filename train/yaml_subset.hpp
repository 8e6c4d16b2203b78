#pragma once
// The YAML subset the training configs use, read into JSON values: block mappings nested by
// indentation (spaces only), `key: scalar`, flow sequences of scalars (`[a, b]`), block
// sequences of scalars (`- a`), `#` comments, plain or quoted scalars. Scalars become
// booleans (true/false), null (null, ~), integers, floats or strings, as YAML 1.2's core
// schema reads them. Anything else (anchors, multi-line scalars, tabs, duplicate keys) is an
// Error naming the file and line: a config is never half-understood.
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

namespace epc::train {

nlohmann::json parse_yaml_subset(const std::string& text, const std::string& source_name);
nlohmann::json read_yaml_subset(const std::filesystem::path& file);

}  // namespace epc::train
