#include "train/yaml_config.hpp"

#include <charconv>
#include <fstream>
#include <set>
#include <sstream>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "engine/error.hpp"

namespace epc::train {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// YAML 1.2's core schema for a plain scalar, as the configs have always been read.
json resolve(const std::string& s) {
  if (s == "true" || s == "True" || s == "TRUE") return true;
  if (s == "false" || s == "False" || s == "FALSE") return false;
  if (s == "null" || s == "~" || s == "Null" || s == "NULL" || s.empty()) return nullptr;
  int64_t i = 0;
  const auto [pi, ei] = std::from_chars(s.data(), s.data() + s.size(), i);
  if (ei == std::errc() && pi == s.data() + s.size()) return i;
  double d = 0;
  const auto [pd, ed] = std::from_chars(s.data(), s.data() + s.size(), d);
  if (ed == std::errc() && pd == s.data() + s.size()) return d;
  return s;
}

// Aliases share nodes, so a few lines can name a tree of billions of values ("billion laughs"),
// and an alias inside its own anchor a cycle. Configs are small and shallow: these bound both.
constexpr size_t kMaxValues = 100000;
constexpr int kMaxDepth = 64;

class Converter {
 public:
  explicit Converter(YamlDocument& doc) : doc_(doc) {}

  json value(const YAML::Node& n, const std::string& path, int depth = 0) {
    if (++values_ > kMaxValues)
      fail(n, "more than " + std::to_string(kMaxValues) + " values once aliases are expanded (a config is smaller)");
    if (depth > kMaxDepth) fail(n, "nested deeper than " + std::to_string(kMaxDepth) + " levels (an alias inside its own anchor?)");
    switch (n.Type()) {
      case YAML::NodeType::Scalar:
        if (n.Tag() == "?") return resolve(n.Scalar());
        if (n.Tag() == "!" || n.Tag() == "tag:yaml.org,2002:str") return n.Scalar();  // quoted, block
        fail(n, "the tag " + printable(n.Tag()) + " is not supported");
      case YAML::NodeType::Sequence: {
        json out = json::array();
        for (const YAML::Node& e : n) out.push_back(value(e, path, depth + 1));
        return out;
      }
      case YAML::NodeType::Map: {
        json out = json::object();
        mapping(n, path, out, depth);
        return out;
      }
      default: return nullptr;
    }
  }

 private:
  [[noreturn]] void fail(const YAML::Node& n, const std::string& what) const {
    throw Error(at(n.Mark()) + ": " + what);
  }
  std::string at(const YAML::Mark& m) const {
    return m.line < 0 ? doc_.origin.name : doc_.origin.name + ":" + std::to_string(m.line + 1);
  }

  // The keys of `n` into `out`. `<<: *anchor` (or a list of them, the first listed winning)
  // adds the keys of other mappings, which the mapping's own keys override (YAML 1.1's merge key).
  void mapping(const YAML::Node& n, const std::string& path, json& out, int depth) {
    if (depth > kMaxDepth) fail(n, "nested deeper than " + std::to_string(kMaxDepth) + " levels (an alias inside its own anchor?)");
    std::vector<YAML::Node> merges;
    for (const auto& kv : n)
      if (is_merge(kv.first)) {
        if (!kv.second.IsSequence()) merges.push_back(kv.second);
        else
          for (const YAML::Node& m : kv.second) merges.push_back(m);
      }
    for (auto m = merges.rbegin(); m != merges.rend(); ++m) {
      if (!m->IsMap()) fail(*m, "'<<' merges a mapping or a list of mappings");
      json merged = json::object();
      mapping(*m, path, merged, depth + 1);
      for (auto& [key, v] : merged.items()) out[key] = std::move(v);
    }
    std::set<std::string> own;
    for (const auto& kv : n) {
      const YAML::Node& k = kv.first;
      if (is_merge(k)) continue;
      if (!k.IsScalar()) fail(k, "a key must be a plain name");
      const std::string key = k.Scalar(), full = path.empty() ? key : path + "." + key;
      if (!own.insert(key).second) fail(k, "duplicate key '" + printable(full) + "'");
      doc_.origin.lines[full] = at(k.Mark());
      out[key] = value(kv.second, full, depth + 1);
    }
  }
  static bool is_merge(const YAML::Node& k) { return k.IsScalar() && k.Tag() == "?" && k.Scalar() == "<<"; }

  YamlDocument& doc_;
  size_t values_ = 0;
};

std::string read_text(const fs::path& file) {
  std::ifstream in(file);
  if (!in) throw Error("cannot read config " + file.string());
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

YamlDocument read_chain(const fs::path& file, std::vector<fs::path>& chain) {
  YamlDocument doc = parse_yaml(read_text(file), file.string());
  json& j = doc.values;
  if (!j.contains("base")) return doc;
  const std::string where = doc.origin.where("base");
  if (!j["base"].is_string()) throw Error(where + ": 'base' must be a file name");
  const fs::path base = file.parent_path() / j["base"].get<std::string>();
  std::error_code ec;  // a name too long or a loop of links reads as "not a file", not as an exception
  if (!fs::is_regular_file(base, ec)) throw Error(where + ": 'base' " + printable(base.string()) + " is not a file");
  std::string cycle;
  for (const fs::path& f : chain) cycle += printable(f.string()) + " -> ";
  for (const fs::path& f : chain)
    if (fs::equivalent(f, base, ec))
      throw Error(where + ": 'base' includes a config again: " + cycle + printable(base.string()));
  chain.push_back(base);
  YamlDocument merged = read_chain(base, chain);
  j.erase("base");
  doc.origin.lines.erase("base");
  merged.values.merge_patch(j);
  for (auto& [key, line] : doc.origin.lines) merged.origin.lines[key] = line;
  merged.origin.name = doc.origin.name;
  return merged;
}

}  // namespace

YamlDocument parse_yaml(const std::string& text, const std::string& name) {
  YamlDocument doc;
  doc.origin.name = name;
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw Error(name + ":" + std::to_string(e.mark.line + 1) + ":" + std::to_string(e.mark.column + 1) + ": " +
                printable(e.msg));
  }
  doc.values = Converter(doc).value(root, "");
  if (doc.values.is_null()) doc.values = json::object();
  if (!doc.values.is_object()) throw Error(name + ": a config must be a mapping of settings");
  return doc;
}

YamlDocument read_yaml_config(const fs::path& file) {
  std::vector<fs::path> chain{file};
  return read_chain(file, chain);
}

}  // namespace epc::train
