// epc-train: short runs of every stage lower their loss, resume is bitwise exact across a stage
// boundary, bad input gives clear errors (the configs: test_config.cpp).
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <functional>
#include <limits>
#include <map>
#include <filesystem>
#include <fstream>
#include <string>

#include "engine/checkpoint.hpp"
#include "engine/error.hpp"
#include "tests/support/test_env.hpp"
#include "data/datasets.hpp"
#include "data/kitti_io.hpp"
#include "data/loader.hpp"
#include "engine/optim.hpp"
#include "nets/model.hpp"
#include "train/config.hpp"
#include "train/stage_graph.hpp"
#include "train/trainer.hpp"
#include "tests/train/train_fixtures.hpp"

namespace epc::train {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace test_fixtures;

void expect_error(const std::function<void()>& f, const std::string& fragment) {
  try {
    f();
    ADD_FAILURE() << "expected an error containing '" << fragment << "'";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

TEST(Train, MissingDataFolderIsAClearError) {
  TrainOptions o;
  o.data_dir = "/nonexistent/epc/data";
  o.out_dir = temp_dir("missing");
  o.quiet = true;
  expect_error([&] { train(test::ctx(), micro_config(), o); }, "/nonexistent/epc/data does not exist");
  TrainConfig c = micro_config();
  c.data.val_drives = {"2000_01_01/no_such_drive_sync"};
  o.data_dir = synthetic_data();
  expect_error([&] { train(test::ctx(), c, o); }, "'2000_01_01/no_such_drive_sync' is not under");
}

// Options of a quiet run on the synthetic set into a fresh folder.
TrainOptions run_options(const std::string& name) {
  TrainOptions o;
  o.data_dir = synthetic_data();
  o.out_dir = temp_dir(name);
  o.quiet = true;
  return o;
}

// Mean loss of the first and of the last log window of each stage, from metrics.jsonl.
std::map<std::string, std::pair<double, double>> first_last_loss(const fs::path& run) {
  std::map<std::string, std::pair<double, double>> out;
  std::ifstream in(run / "metrics.jsonl");
  std::string line;
  while (std::getline(in, line)) {
    const json j = json::parse(line);
    if (j["event"] != "train") continue;
    const std::string s = j["stage"];
    const double loss = j["loss"];
    if (!out.count(s)) out[s] = {loss, loss};
    out[s].second = loss;
  }
  return out;
}

TEST(Train, ShortRunOfEveryStageLowersItsLoss) {
  TrainConfig c = micro_config();
  c.depth_motion.steps = 40;
  c.flow.steps = 40;
  c.flow.lr = 1e-3f;
  c.hmp_stage.steps = 30;
  c.hmp_stage.lr = 1e-3f;
  c.schedule.log_every = 10;
  c.schedule.validate_every = 40;
  c.schedule.summary_png = true;
  TrainOptions o = run_options("short");
  const TrainResult r = train(test::ctx(), c, o);
  EXPECT_TRUE(r.finished);
  EXPECT_EQ(r.steps_done, 110);
  const auto losses = first_last_loss(o.out_dir);
  for (const char* stage : {"depth_motion", "flow", "hmp"}) {
    SCOPED_TRACE(stage);
    ASSERT_TRUE(losses.count(stage));
    EXPECT_LT(losses.at(stage).second, losses.at(stage).first);
  }
  EXPECT_TRUE(fs::exists(o.out_dir / "model.safetensors"));
  ASSERT_TRUE(fs::exists(o.out_dir / "summary_00000040.png"));
  // 2 x 4 panels: the synthetic set has no obj_map (tests/train/test_summary.cpp: with one).
  EXPECT_EQ(data::read_png_size(o.out_dir / "summary_00000040.png"),
            (std::array<int, 2>{2 * int(c.model.width), 4 * int(c.model.height)}));
  // A validation line with the depth metrics, and the baseline.
  std::ifstream in(o.out_dir / "metrics.jsonl");
  std::string line;
  bool validation = false, baseline = false;
  while (std::getline(in, line)) {
    const json j = json::parse(line);
    validation = validation || (j["event"] == "validation" && j["depth"]["images"].get<int>() > 0);
    baseline = baseline || (j["event"] == "baseline" && j["train_mean"]["abs_rel"].get<double>() > 0);
  }
  EXPECT_TRUE(validation);
  EXPECT_TRUE(baseline);
}

TEST(Train, NonFiniteLossStopsNamingTheTermAndKeepsTheLastGoodCheckpoint) {
  // An absurd learning rate (no config file could set it: the config checks forbid it): the
  // first update moves every weight by ~FLT_MAX, so the next forward pass overflows.
  TrainConfig c = micro_config();
  c.depth_motion.steps = 6;
  c.depth_motion.lr = std::numeric_limits<float>::max();
  c.flow.steps = c.hmp_stage.steps = 0;
  c.schedule.checkpoint_every = 1;
  c.schedule.keep_checkpoints = 10;
  TrainOptions o = run_options("nonfinite");
  std::string message;
  try {
    train(test::ctx(), c, o);
  } catch (const Error& e) {
    message = e.what();
  }
  ASSERT_NE(message.find("non-finite loss term '"), std::string::npos) << message;
  EXPECT_NE(message.find("at stage depth_motion step"), std::string::npos) << message;
  const auto files = list_checkpoints(o.out_dir);
  ASSERT_FALSE(files.empty());
  EXPECT_NE(message.find(files.back().string()), std::string::npos) << message;
  // The failing step was not saved: the last checkpoint is one step before it.
  const auto step_at = message.find(" step ") + 6;
  EXPECT_EQ(std::stoll(message.substr(step_at)), int64_t(files.size()) + 1) << message;
  EXPECT_FALSE(fs::exists(o.out_dir / "model.safetensors"));
}

// The flow and hmp stages stack both directions into one batch of 2N. With a storage-binding
// limit (EPC_MAX_STORAGE_RANGE: 1.5 MiB) below the size of PWC-Net's last stacked dense concatenations (1.6
// MiB here; 480 MiB for the paper's flow batch at 832x256) the convolutions take them in batch
// slices and the step computes the same losses (the sliced weight gradients sum in another
// order, which the loss of the first step does not see).
TEST(StageGraph, StackedStagesRunWithTensorsOverOneBinding) {
  const TrainConfig c = micro_config();
  auto ds = std::make_shared<data::KittiRawDataset>([] {
    data::KittiRawOptions o;
    o.root = synthetic_data();
    return o;
  }());
  for (Stage stage : {Stage::Flow, Stage::Hmp}) {
    const StageSpec& spec = stage_spec(stage);
    data::Loader loader(ds, loader_options(c, spec));
    data::Batch batch;
    ASSERT_TRUE(loader.next(batch));
    std::vector<std::vector<std::pair<std::string, float>>> terms;
    const bool profiled = test::ctx().timestamps_supported();
    std::vector<size_t> conv_forward_dispatches;
    for (bool limited : {false, true}) {
      if (limited) setenv("EPC_MAX_STORAGE_RANGE", "1572864", 1);  // parameter buckets follow it too
      try {
        nets::Model model(test::ctx(), c.model);
        model.init(3);
        Adam adam(parameters(model, spec.trains), {1e-4f});
        StageGraph g(test::ctx(), model, c, spec, adam, {.profile = profiled});
        g.set_batch(batch);
        g.run();  // also applies one Adam step: compare the losses, which come before it
        const StepLosses losses = g.losses();
        terms.push_back(losses.terms);
        terms.back().emplace_back("loss", losses.total);
        if (profiled) {  // conv2d's forward dispatches: more when it slices
          size_t n = 0;
          for (const OpProfile& r : g.profile())
            if (r.op.rfind("conv2d", 0) == 0 && r.op.find("bwd") == std::string::npos) n += r.calls;
          conv_forward_dispatches.push_back(n);
        }
      } catch (...) {
        unsetenv("EPC_MAX_STORAGE_RANGE");
        throw;
      }
      unsetenv("EPC_MAX_STORAGE_RANGE");
    }
    ASSERT_EQ(terms[0].size(), terms[1].size());
    for (size_t i = 0; i < terms[0].size(); ++i) {
      EXPECT_EQ(terms[0][i].first, terms[1][i].first);
      EXPECT_EQ(terms[0][i].second, terms[1][i].second) << stage_name(stage) << " " << terms[0][i].first;
    }
    if (profiled) {
      EXPECT_GT(conv_forward_dispatches[1], conv_forward_dispatches[0]) << stage_name(stage) << ": nothing was sliced";
    }
  }
}

TEST(Train, ResumeIsBitwiseExactAcrossAStageBoundary) {
  TrainConfig c = micro_config();
  c.depth_motion.steps = 6;
  c.flow.steps = 6;
  c.hmp_stage.steps = 4;
  c.schedule.checkpoint_every = 4;
  c.schedule.keep_checkpoints = 2;
  TrainOptions straight = run_options("straight");
  ASSERT_TRUE(train(test::ctx(), c, straight).finished);

  TrainOptions split = straight;
  split.out_dir = temp_dir("split");
  split.max_steps = 9;  // inside the flow stage
  const TrainResult first = train(test::ctx(), c, split);
  EXPECT_FALSE(first.finished);
  EXPECT_EQ(first.steps_done, 9);
  expect_error([&] { train(test::ctx(), c, split); }, "pass --resume");
  {  // the checkpoint as written before the top-level `hmp` switch went: it resumes all the same
    const fs::path last = list_checkpoints(split.out_dir).back();
    SafeTensors st = read_safetensors(last);
    json stored = json::parse(st.metadata.at("epc.train.config"));
    stored["hmp"] = true;
    st.metadata["epc.train.config"] = stored.dump();
    write_safetensors(last, st);
  }
  split.max_steps.reset();
  split.resume = true;
  const TrainResult second = train(test::ctx(), c, split);
  EXPECT_TRUE(second.finished);
  EXPECT_EQ(second.steps_done, 16);
  EXPECT_LE(list_checkpoints(split.out_dir).size(), 2u);

  expect_same_weights(straight.out_dir / "model.safetensors", split.out_dir / "model.safetensors");
  // A changed configuration cannot resume exactly.
  TrainConfig other = c;
  other.loss.beta = 0.25f;
  expect_error([&] { train(test::ctx(), other, split); }, "configuration differs");
}

TEST(Train, InitStartsFromGivenWeightsAndRejectsAnotherModel) {
  TrainConfig c = micro_config();
  c.depth_motion.steps = 3;
  c.flow.steps = c.hmp_stage.steps = 0;
  TrainOptions first = run_options("init_source");
  ASSERT_TRUE(train(test::ctx(), c, first).finished);
  // Every stage skipped: the run ends with exactly the weights it was given.
  TrainConfig none = c;
  none.depth_motion.steps = 0;
  TrainOptions init = first;
  init.out_dir = temp_dir("init");
  init.init = first.out_dir / "model.safetensors";
  ASSERT_TRUE(train(test::ctx(), none, init).finished);
  expect_same_weights(first.out_dir / "model.safetensors", init.out_dir / "model.safetensors");
  TrainConfig wider = none;
  wider.model.depth_width = 0.5;
  init.out_dir = temp_dir("init_wider");
  expect_error([&] { train(test::ctx(), wider, init); }, "does not match the configured model");
  init.init = "/nonexistent/model.safetensors";
  init.out_dir = temp_dir("init_missing");
  expect_error([&] { train(test::ctx(), none, init); }, "--init: no file /nonexistent/model.safetensors");
}

}  // namespace
}  // namespace epc::train
