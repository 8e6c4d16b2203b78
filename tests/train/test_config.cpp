// Training configs: YAML through yaml-cpp, `base:` includes, strict keys with file and line in
// the errors, the shipped configs and their schedules, the docs table generated from the field list.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "engine/error.hpp"
#include "nets/model.hpp"
#include "tests/support/op_harness.hpp"
#include "train/config.hpp"
#include "train/yaml_config.hpp"

namespace epc::train {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using test::expect_error;

// A fresh folder for config files of one test.
class ConfigFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() / ("epc_test_config_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path write(const std::string& name, const std::string& text) {
    const fs::path p = dir_ / name;
    fs::create_directories(p.parent_path());
    std::ofstream(p) << text;
    return p;
  }
  fs::path dir_;
};

TEST(TrainConfig, YamlReadsNestedMappingsListsAndScalars) {
  const YamlDocument d = parse_yaml(
      "# comment\nname: tiny   # trailing comment\nmodel:\n  height: 64\n  width_f: 0.25\n  flag: true\n"
      "list: [a, 'b c', 3]\nblock:\n  - x\n  - 2\nquoted: \"a # not a comment\"\nnumber_text: '12'\nempty:\n",
      "t.yaml");
  const json& j = d.values;
  EXPECT_EQ(j["name"], "tiny");
  EXPECT_EQ(j["model"]["height"], 64);
  EXPECT_DOUBLE_EQ(j["model"]["width_f"].get<double>(), 0.25);
  EXPECT_EQ(j["model"]["flag"], true);
  EXPECT_EQ(j["list"], json::array({"a", "b c", 3}));
  EXPECT_EQ(j["block"], json::array({"x", 2}));
  EXPECT_EQ(j["quoted"], "a # not a comment");
  EXPECT_EQ(j["number_text"], "12");
  EXPECT_TRUE(j["empty"].is_null());
  EXPECT_EQ(d.origin.where("model.flag"), "t.yaml:6");
  EXPECT_EQ(parse_yaml("# only a comment\n", "t.yaml").values, json::object());
}

TEST(TrainConfig, YamlFlowMappingsAnchorsAndMergeKeys) {
  const YamlDocument d = parse_yaml(
      "stages:\n"
      "  depth_motion: &stage {steps: 6, batch: 2}\n"
      "  flow: {<<: *stage, lr: 1.0e-4}\n"
      "  hmp: *stage\n"
      "data: {val_drives: [a/b_sync, c/d_sync]}\n",
      "t.yaml");
  const TrainConfig c = config_from_json(d.values, d.origin);
  for (const StageConfig* s : {&c.depth_motion, &c.flow, &c.hmp_stage}) {
    EXPECT_EQ(s->steps, 6);
    EXPECT_EQ(s->batch, 2);
  }
  EXPECT_EQ(c.flow.lr, static_cast<float>(1.0e-4));
  EXPECT_EQ(c.hmp_stage.lr, TrainConfig{}.hmp_stage.lr);
  EXPECT_EQ(c.data.val_drives, (std::vector<std::string>{"a/b_sync", "c/d_sync"}));
}

// Floats are read as doubles and rounded once to float, as the configs always were.
TEST(TrainConfig, FloatsReadAsBefore) {
  const YamlDocument d = parse_yaml(
      "loss: {vs: 2.0e-3, beta: 1e-4, dne: 0.5, st: .5, ms: 1E-4, vis: 3, edge_alpha: 0.1, dne_edge: 123456789.123}\n"
      "model: {depth_width: 0.1, min_depth: 1e-3}\n",
      "t.yaml");
  const TrainConfig c = config_from_json(d.values, d.origin);
  EXPECT_EQ(c.loss.vs, static_cast<float>(2.0e-3));
  EXPECT_EQ(c.loss.vs, 2.0e-3f);
  EXPECT_EQ(c.loss.beta, 1e-4f);
  EXPECT_EQ(c.loss.dne, 0.5f);
  EXPECT_EQ(c.loss.st, 0.5f);
  EXPECT_EQ(c.loss.ms, 1e-4f);
  EXPECT_EQ(c.loss.vis, 3.0f);
  EXPECT_EQ(c.loss.edge_alpha, 0.1f);
  EXPECT_EQ(c.loss.dne_edge, static_cast<float>(123456789.123));
  EXPECT_EQ(c.model.depth_width, 0.1);
  EXPECT_EQ(c.model.min_depth, 1e-3f);
}

TEST(TrainConfig, YamlErrorsNameTheFileAndLine) {
  expect_error([] { parse_yaml("a: 1\na: 2\n", "t.yaml"); }, {"t.yaml:2: duplicate key 'a'"});
  expect_error([] { parse_yaml("a:\n  b: 1\n  b: 2\n", "t.yaml"); }, {"t.yaml:3: duplicate key 'a.b'"});
  expect_error([] { parse_yaml("a:\n\tb: 1\n", "t.yaml"); }, {"t.yaml:2:"});
  expect_error([] { parse_yaml("a: {b: 1\n", "t.yaml"); }, {"t.yaml:"});
  expect_error([] { parse_yaml("a: 1\n   b: 2\n", "t.yaml"); }, {"t.yaml:2:"});
  expect_error([] { parse_yaml("just text\n", "t.yaml"); }, {"t.yaml: a config must be a mapping"});
  expect_error([] { parse_yaml("a: !!int 3\n", "t.yaml"); }, {"t.yaml:1: the tag"});
  expect_error([] { parse_yaml("? [a, b]\n: 1\n", "t.yaml"); }, {"t.yaml:1: a key must be a plain name"});
}

TEST(TrainConfig, ConfigErrorsNameTheFileTheLineAndTheFullKey) {
  const auto read = [](const std::string& text) {
    const YamlDocument d = parse_yaml(text, "c.yaml");
    config_from_json(d.values, d.origin);
  };
  expect_error([&] { read("name: x\nstages:\n  flow:\n    stepz: 3\n"); },
               {"c.yaml:4: 'stages.flow.stepz' is not a known setting (docs/training.md lists them)"});
  expect_error([&] { read("stages:\n  flow:\n    lr: 2\n"); }, {"c.yaml:3: 'stages.flow.lr' must be in (0, 1) (got 2)"});
  expect_error([&] { read("stages: {flow: {steps: 1.5}}\n"); }, {"c.yaml:1: 'stages.flow.steps' must be an integer"});
  expect_error([&] { read("model:\n  height: tall\n"); }, {"c.yaml:2: 'model.height' must be an integer"});
  expect_error([&] { read("model:\n  width: 100\n"); }, {"c.yaml:2: 'model.width' must be a positive multiple of 64"});
  expect_error([&] { read("model:\n  sources: 2\n"); }, {"c.yaml:2: 'model.sources' is not a known setting"});
  expect_error([&] { read("\nmodel: {min_depth: 200}\n"); }, {"c.yaml:2: model config: depth range"});
  expect_error([&] { read("stereo: 1\n"); }, {"c.yaml:1: 'stereo' must be true or false"});
  expect_error([&] { read("seed: -1\n"); }, {"c.yaml:1: 'seed' must not be negative"});
  expect_error([&] { read("data:\n  format: png\n"); }, {"c.yaml:2: 'data.format' must be kitti_raw (got 'png')"});
  expect_error([&] { read("data: {val_drives: x}\n"); }, {"'data.val_drives' must be a list of strings"});
  expect_error([&] { read("schedule: {keep_checkpoints: 0}\n"); }, {"'schedule.keep_checkpoints' must be at least 1"});
  expect_error([&] { read("loss: {scales: 5}\n"); }, {"'loss.scales' must be in [1, 4]"});
  expect_error([&] { read("stages: 3\n"); }, {"c.yaml:1: 'stages' must be a mapping"});
  expect_error([&] { read("stages.flow: {steps: 1}\n"); }, {"'stages.flow' is not a known setting"});
  // The one way to switch a stage off is its steps: 0.
  expect_error([&] { read("hmp: false\n"); }, {"c.yaml:1: 'hmp' is no longer a setting", "stages.hmp.steps: 0"});
  // JSON has no lines: the errors name the source.
  expect_error([] { config_from_json(json{{"lossy", 1}}); }, {"config: 'lossy' is not a known setting"});
  expect_error([] { config_from_json(json{{"stages", {{"hmp", {{"lr", -1}}}}}}, {"c.json"}); },
               {"c.json: 'stages.hmp.lr' must be in (0, 1)"});
}

TEST_F(ConfigFiles, BaseIncludesChainRelativeToTheIncludingFile) {
  write("a/base.yaml", "name: base\nseed: 5\nstages:\n  flow: {steps: 7, lr: 0.5}\ndata: {val_frames: 3}\n");
  write("a/mid.yaml", "base: base.yaml\nname: mid\nstages:\n  flow: {steps: 9}\n");
  const fs::path top = write("top.yaml", "base: a/mid.yaml\nseed: 6\ndata:\n  val_frames:\nloss: {dne: 0.5}\n");
  const TrainConfig c = read_config(top);
  EXPECT_EQ(c.name, "mid");
  EXPECT_EQ(c.seed, 6u);
  EXPECT_EQ(c.flow.steps, 9);      // mappings merge key by key
  EXPECT_EQ(c.flow.lr, 0.5f);
  EXPECT_EQ(c.data.val_frames, TrainConfig{}.data.val_frames);  // null: back to the default
  EXPECT_EQ(c.loss.dne, 0.5f);
  // Errors name the file that set the key, also through a base.
  write("a/bad.yaml", "name: bad\nstages:\n  hmp: {batch: 0}\n");
  expect_error([&] { read_config(write("b.yaml", "base: a/bad.yaml\n")); }, {"a/bad.yaml:3: 'stages.hmp.batch' must be at least 1"});
  expect_error([&] { read_config(write("c.yaml", "base: a/bad.yaml\nstages: {hmp: {batch: 1, lr: 7}}\n")); },
               {"c.yaml:2: 'stages.hmp.lr' must be in (0, 1)"});
}

TEST_F(ConfigFiles, BaseCyclesAndMissingFilesAreErrors) {
  write("x.yaml", "base: y.yaml\n");
  write("y.yaml", "name: y\nbase: x.yaml\n");
  expect_error([&] { read_config(dir_ / "x.yaml"); }, {"y.yaml:2: 'base' includes a config again"});
  expect_error([&] { read_config(write("self.yaml", "base: ./self.yaml\n")); }, {"includes a config again"});
  expect_error([&] { read_config(write("m.yaml", "\nbase: nothere.yaml\n")); }, {"m.yaml:2: 'base'"});
  expect_error([&] { read_config(write("n.yaml", "base: [a]\n")); }, {"n.yaml:1: 'base' must be a file name"});
  expect_error([&] { read_config(dir_ / "absent.yaml"); }, {"cannot read config"});
}

TEST(TrainConfig, EveryShippedConfigParses) {
  size_t n = 0;
  for (const auto& e : fs::directory_iterator(EPC_CONFIG_DIR))
    if (e.path().extension() == ".yaml") {
      SCOPED_TRACE(e.path().string());
      const TrainConfig c = read_config(e.path());
      // The printed defaults read back to the same configuration.
      EXPECT_EQ(to_json(config_from_json(to_json(c))), to_json(c));
      ++n;
    }
  EXPECT_GE(n, 6u);  // tiny, kitti and the four ablations
}

// The ablations switch stages off by their steps alone (400 / 400 / 100 in tiny.yaml).
TEST(TrainConfig, AblationsKeepTheirSchedules) {
  const auto schedule = [](const char* name) {
    const TrainConfig c = read_config(fs::path(EPC_CONFIG_DIR) / name);
    return std::vector<int64_t>{c.stereo, c.depth_motion.steps, c.flow.steps, c.hmp_stage.steps};
  };
  EXPECT_EQ(schedule("tiny.yaml"), (std::vector<int64_t>{1, 400, 400, 100}));
  EXPECT_EQ(schedule("full.yaml"), (std::vector<int64_t>{1, 400, 400, 100}));
  EXPECT_EQ(schedule("mono_hmp.yaml"), (std::vector<int64_t>{0, 400, 400, 100}));
  EXPECT_EQ(schedule("mono.yaml"), (std::vector<int64_t>{0, 400, 0, 0}));
  EXPECT_EQ(schedule("stereo.yaml"), (std::vector<int64_t>{1, 400, 0, 0}));
}

// A checkpoint's stored config from before the `hmp` switch went still resumes.
TEST(TrainConfig, StoredConfigsWithTheOldHmpSwitchMatch) {
  const TrainConfig c = read_config(fs::path(EPC_CONFIG_DIR) / "mono.yaml");
  json old = to_json(c);
  old["hmp"] = false;
  old["stages"]["hmp"]["steps"] = 100;  // ignored by the trainer with hmp: false
  EXPECT_TRUE(same_config(old.dump(), c));
  EXPECT_TRUE(same_config(to_json(c).dump(), c));
  const TrainConfig t = read_config(fs::path(EPC_CONFIG_DIR) / "tiny.yaml");
  json old_tiny = to_json(t);
  old_tiny["hmp"] = true;
  EXPECT_TRUE(same_config(old_tiny.dump(), t));
  EXPECT_FALSE(same_config(old.dump(), t));
  TrainConfig other = t;
  other.loss.beta = 0.25f;
  EXPECT_FALSE(same_config(old_tiny.dump(), other));
  EXPECT_FALSE(same_config("not json", t));
}

// docs/training.md's key table is the one epc-train --config-reference prints.
TEST(TrainConfig, DocsTableIsTheGeneratedReference) {
  std::ifstream in(fs::path(EPC_DOCS_DIR) / "training.md");
  ASSERT_TRUE(in);
  std::string line, table;
  bool inside = false;
  while (std::getline(in, line)) {
    if (line.starts_with("| key | default | allowed | meaning |")) inside = true;
    if (inside && !line.starts_with("|")) break;
    if (inside) table += line + "\n";
  }
  EXPECT_EQ(table, config_reference())
      << "regenerate the table of docs/training.md with epc-train --config-reference";
}

TEST(ModelConfig, CheckpointJsonRoundTripsAndIsStrict) {
  nets::ModelConfig m;
  m.height = 128;
  m.depth_width = 0.25;
  m.min_depth = 0.5f;
  m.mask = false;
  EXPECT_EQ(nets::model_config_from_json(nets::to_json(m)), m);
  EXPECT_EQ(nets::to_json(m).size(), 13u);  // every field, sources, edges and mask too
  // A checkpoint written before the key existed had SfMLearner's translation scale.
  json legacy = nets::to_json(m);
  legacy.erase("pose_translation_scale");
  m.pose_translation_scale = 0.25f;
  EXPECT_EQ(nets::model_config_from_json(nets::to_json(m)).pose_translation_scale, 0.25f);
  EXPECT_EQ(nets::model_config_from_json(legacy).pose_translation_scale, 0.01f);
  // And before the length search: MotionNet's own translation.
  json before_search = nets::to_json(m);
  before_search.erase("pose_scale_search");
  m.pose_scale_search = 25;
  EXPECT_EQ(nets::model_config_from_json(nets::to_json(m)).pose_scale_search, 25);
  EXPECT_EQ(nets::model_config_from_json(before_search).pose_scale_search, 0);
  m.pose_scale_search = 0;
  // The training config's model section is the same list, less what the trainer fixes.
  TrainConfig c;
  c.model = m;
  c.model.mask = true;
  json section = nets::to_json(c.model);
  for (const char* fixed : {"sources", "edges", "mask"}) section.erase(fixed);
  EXPECT_EQ(to_json(c)["model"], section);
  expect_error([] { nets::model_config_from_json(json{{"heigth", 64}}); }, {"model config: 'heigth' is not a known setting"});
  expect_error([] { nets::model_config_from_json(json{{"sources", 9}}); }, {"model config: 'sources' must be in [1, 4] (got 9)"});
  expect_error([] { nets::model_config_from_json(json{{"edges", 1}}); }, {"model config: 'edges' must be true or false"});
  expect_error([] { nets::model_config_from_json(json::array()); }, {"model config: must be a mapping"});
  nets::ModelConfig bad;
  bad.flow_width = 5;
  expect_error([&] { bad.validate(); }, {"model config: 'flow_width' must be in (0, 4] (got 5)"});
}

}  // namespace
}  // namespace epc::train
