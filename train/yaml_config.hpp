#pragma once
// Config files: YAML (through yaml-cpp) read into JSON values, with the file and line of every
// key for the errors of the reader (engine/settings.hpp). Plain scalars are resolved as YAML
// 1.2's core schema reads them (true/false, null/~, integers, floats, else strings; a float is
// read as a double, as a JSON number); quoted and block scalars are strings. Anchors, aliases
// and `<<` merge keys are resolved. A duplicate key or a mapping as a key is an Error.
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "engine/settings.hpp"

namespace epc::train {

struct YamlDocument {
  nlohmann::json values;      // an object: an empty document is an empty mapping
  settings::Origin origin;    // the file, and "file:line" per dotted key
};

// `name` names the text in errors and in origin.
YamlDocument parse_yaml(const std::string& text, const std::string& name);
// A config file. `base: other.yaml` (relative to the including file) includes another config:
// its settings overridden key by key (mappings merge recursively, everything else replaces,
// null removes); chains are allowed, a cycle is an Error.
YamlDocument read_yaml_config(const std::filesystem::path& file);

}  // namespace epc::train
