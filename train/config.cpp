#include "train/config.hpp"

#include <set>

#include "engine/error.hpp"
#include "train/yaml_subset.hpp"

namespace epc::train {
namespace {

using nlohmann::json;

// Walks one mapping: each read() consumes a key; finish() rejects what is left.
class Section {
 public:
  Section(const json& j, std::string path, const std::string& source) : j_(j), path_(std::move(path)), source_(source) {
    if (!j_.is_null() && !j_.is_object()) fail(path_.empty() ? "the config" : path_, "must be a mapping");
  }
  ~Section() noexcept(false) {
    if (std::uncaught_exceptions()) return;
    if (j_.is_object())
      for (const auto& [key, value] : j_.items())
        if (!seen_.count(key)) fail(name(key), "is not a known setting (docs/training.md lists them)");
  }
  template <class T>
  void read(const char* key, T& out) {
    seen_.insert(key);
    if (!j_.is_object() || !j_.contains(key) || j_.at(key).is_null()) return;
    const json& v = j_.at(key);
    if constexpr (std::is_same_v<T, bool>) {
      if (!v.is_boolean()) fail(name(key), "must be true or false");
      out = v.get<bool>();
    } else if constexpr (std::is_integral_v<T>) {
      if (!v.is_number_integer()) fail(name(key), "must be an integer");
      if constexpr (std::is_unsigned_v<T>)
        if (v.get<int64_t>() < 0) fail(name(key), "must not be negative");
      out = v.get<T>();
    } else if constexpr (std::is_floating_point_v<T>) {
      if (!v.is_number()) fail(name(key), "must be a number");
      out = v.get<T>();
    } else if constexpr (std::is_same_v<T, std::string>) {
      if (!v.is_string()) fail(name(key), "must be a string");
      out = v.get<std::string>();
    } else if constexpr (std::is_same_v<T, std::vector<std::string>>) {
      if (!v.is_array()) fail(name(key), "must be a list of strings");
      out.clear();
      for (const json& e : v) {
        if (!e.is_string()) fail(name(key), "must be a list of strings");
        out.push_back(e.get<std::string>());
      }
    }
  }
  Section sub(const char* key) {
    seen_.insert(key);
    static const json kNull;
    return Section(j_.is_object() && j_.contains(key) ? j_.at(key) : kNull, name(key), source_);
  }
  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw Error(source_ + ": '" + key + "' " + what);
  }
  std::string name(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

 private:
  const json& j_;
  std::string path_;
  const std::string& source_;
  std::set<std::string> seen_;
};

void read_stage(Section s, StageConfig& c) {
  s.read("steps", c.steps);
  s.read("lr", c.lr);
  s.read("batch", c.batch);
  s.read("lr_decay", c.lr_decay);
  if (c.steps < 0) s.fail(s.name("steps"), "must not be negative");
  if (!(c.lr > 0 && c.lr < 1.0f)) s.fail(s.name("lr"), "must be in (0, 1)");
  if (c.batch < 1) s.fail(s.name("batch"), "must be at least 1");
  if (!(c.lr_decay > 0 && c.lr_decay <= 1)) s.fail(s.name("lr_decay"), "must be in (0, 1]");
}

json stage_json(const StageConfig& c) {
  return {{"steps", c.steps}, {"lr", c.lr}, {"batch", c.batch}, {"lr_decay", c.lr_decay}};
}

}  // namespace

TrainConfig config_from_json(const json& j, const std::string& source) {
  TrainConfig c;
  Section root(j, "", source);
  root.read("name", c.name);
  root.read("seed", c.seed);
  root.read("stereo", c.stereo);
  root.read("hmp", c.hmp);
  {
    Section m = root.sub("model");
    auto& mc = c.model;
    m.read("height", mc.height);
    m.read("width", mc.width);
    m.read("depth_width", mc.depth_width);
    m.read("motion_width", mc.motion_width);
    m.read("flow_width", mc.flow_width);
    m.read("min_depth", mc.min_depth);
    m.read("max_depth", mc.max_depth);
    m.read("max_displacement", mc.max_displacement);
    try {
      mc.validate();
    } catch (const Error& e) {
      throw Error(source + ": " + e.what());
    }
  }
  {
    Section d = root.sub("data");
    d.read("format", c.data.format);
    d.read("split", c.data.split);
    d.read("val_drives", c.data.val_drives);
    d.read("val_frames", c.data.val_frames);
    d.read("augment", c.data.augment);
    d.read("threads", c.data.threads);
    if (c.data.format != "kitti_raw") d.fail("data.format", "must be kitti_raw (got '" + c.data.format + "')");
    if (c.data.threads < 0) d.fail("data.threads", "must not be negative");
  }
  {
    Section s = root.sub("stages");
    read_stage(s.sub("depth_motion"), c.depth_motion);
    read_stage(s.sub("flow"), c.flow);
    read_stage(s.sub("hmp"), c.hmp_stage);
  }
  {
    Section l = root.sub("loss");
    auto& lc = c.loss;
    l.read("vs", lc.vs);
    l.read("beta", lc.beta);
    l.read("dne", lc.dne);
    l.read("st", lc.st);
    l.read("ms", lc.ms);
    l.read("vis", lc.vis);
    l.read("edge_alpha", lc.edge_alpha);
    l.read("dne_depth", lc.dne_depth);
    l.read("dne_normal", lc.dne_normal);
    l.read("dne_edge", lc.dne_edge);
    l.read("disparity_smoothness", lc.disparity_smoothness);
    l.read("scales", lc.scales);
    l.read("upsample_scales", lc.upsample_scales);
    l.read("flow_smoothness", lc.flow_smoothness);
    l.read("explain_moving", lc.explain_moving);
    if (lc.scales < 1 || lc.scales > 4) l.fail("loss.scales", "must be 1..4");
  }
  {
    Section s = root.sub("schedule");
    auto& sc = c.schedule;
    s.read("log_every", sc.log_every);
    s.read("checkpoint_every", sc.checkpoint_every);
    s.read("keep_checkpoints", sc.keep_checkpoints);
    s.read("validate_every", sc.validate_every);
    s.read("summary_png", sc.summary_png);
    if (sc.log_every < 1 || sc.checkpoint_every < 1 || sc.validate_every < 1 || sc.keep_checkpoints < 1)
      s.fail("schedule", "intervals and keep_checkpoints must be at least 1");
  }
  return c;
}

json to_json(const TrainConfig& c) {
  const auto& l = c.loss;
  json model = nets::to_json(c.model);
  model.erase("sources");
  model.erase("edges");
  model.erase("mask");
  return {{"name", c.name},
          {"seed", c.seed},
          {"stereo", c.stereo},
          {"hmp", c.hmp},
          {"model", model},
          {"data",
           {{"format", c.data.format}, {"split", c.data.split}, {"val_drives", c.data.val_drives},
            {"val_frames", c.data.val_frames}, {"augment", c.data.augment}, {"threads", c.data.threads}}},
          {"stages",
           {{"depth_motion", stage_json(c.depth_motion)}, {"flow", stage_json(c.flow)}, {"hmp", stage_json(c.hmp_stage)}}},
          {"loss",
           {{"vs", l.vs}, {"beta", l.beta}, {"dne", l.dne}, {"st", l.st}, {"ms", l.ms}, {"vis", l.vis},
            {"edge_alpha", l.edge_alpha}, {"dne_depth", l.dne_depth}, {"dne_normal", l.dne_normal},
            {"dne_edge", l.dne_edge}, {"disparity_smoothness", l.disparity_smoothness}, {"scales", l.scales}, {"upsample_scales", l.upsample_scales},
            {"flow_smoothness", l.flow_smoothness}, {"explain_moving", l.explain_moving}}},
          {"schedule",
           {{"log_every", c.schedule.log_every}, {"checkpoint_every", c.schedule.checkpoint_every},
            {"keep_checkpoints", c.schedule.keep_checkpoints}, {"validate_every", c.schedule.validate_every},
            {"summary_png", c.schedule.summary_png}}}};
}

namespace {

// `base: other.yaml` (relative to the including file): the base's settings, overridden key by
// key (mappings merge recursively, everything else replaces).
json read_with_base(const std::filesystem::path& file, int depth) {
  if (depth > 8) throw Error(file.string() + ": 'base' includes nest too deep (a cycle?)");
  json j = read_yaml_subset(file);
  if (!j.is_object() || !j.contains("base")) return j;
  if (!j["base"].is_string()) throw Error(file.string() + ": 'base' must be a file name");
  json merged = read_with_base(file.parent_path() / j["base"].get<std::string>(), depth + 1);
  j.erase("base");
  merged.merge_patch(j);
  return merged;
}

}  // namespace

TrainConfig read_config(const std::filesystem::path& yaml_file) {
  return config_from_json(read_with_base(yaml_file, 0), yaml_file.string());
}

}  // namespace epc::train
