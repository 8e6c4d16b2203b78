// Data-parallel training on two ranks, run as `mpirun -np 2 test_mpi_train` (ctest label mpi):
// the ranks' weights stay bitwise equal after every step and the loss falls; 2 ranks x batch b
// equal 1 rank x batch b x 2 accumulated micro-batches; a 2-rank resume is bitwise exact and
// refuses another number of ranks; a checkpoint of rank 0 loads in one process for inference;
// a non-finite loss stops both ranks with one message. Every rank runs every test: a test is a
// collective, so the checks that differ by rank are EXPECTs, never early returns.
#include <gtest/gtest.h>
#include <mpi.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <string>

#include "dist/mpi_communicator.hpp"
#include "engine/checkpoint.hpp"
#include "engine/context.hpp"
#include "engine/graph.hpp"
#include "nets/model.hpp"
#include "tests/train/train_fixtures.hpp"
#include "train/checkpoints.hpp"
#include "train/config.hpp"
#include "train/trainer.hpp"

namespace epc::train {
namespace {

namespace fs = std::filesystem;

dist::MpiCommunicator* g_comm = nullptr;
Context* g_ctx = nullptr;
fs::path g_base;  // shared by the ranks of this job (one node: the same parent, mpirun)

dist::Communicator& comm() { return *g_comm; }
Context& ctx() { return *g_ctx; }

// The training tests' micro configuration, every stage off (each test switches its own on).
TrainConfig micro_config() {
  TrainConfig c = test_fixtures::micro_config();  // batch 2 per rank: batch norm needs two values
  for (StageConfig* s : {&c.depth_motion, &c.flow, &c.hmp_stage}) s->steps = 0;
  c.schedule.log_every = 2;
  return c;
}

// A run folder, the same path on every rank; rank 0 empties it.
fs::path run_dir(const std::string& name) {
  const fs::path p = g_base / name;
  if (comm().root()) {
    fs::remove_all(p);
    fs::create_directories(p);
  }
  comm().barrier();
  return p;
}

TrainOptions options(const fs::path& out, dist::Communicator* c) {
  TrainOptions o;
  o.data_dir = g_base / "data";
  o.out_dir = out;
  o.quiet = true;
  o.comm = c;
  return o;
}

uint64_t fnv1a(const std::vector<float>& v, uint64_t h) {
  const auto* p = reinterpret_cast<const unsigned char*>(v.data());
  for (size_t i = 0; i < v.size() * sizeof(float); ++i) h = (h ^ p[i]) * 1099511628211ull;
  return h;
}

// Whether every rank holds bitwise the same learnable weights (both sets, every bucket).
bool same_weights_on_every_rank(nets::Model& m) {
  uint64_t h = 14695981039346656037ull;
  for (ParameterSet* ps : {&m.geometry_params(), &m.flow_params()})
    for (const Bucket& b : ps->buckets()) h = fnv1a(b.values.download(ctx()), h);
  const double mine[2] = {double(h >> 32), double(h & 0xffffffffu)};  // exact in doubles
  const std::vector<double> all = comm().allgather(mine);
  for (size_t r = 1; r < all.size() / 2; ++r)
    if (all[2 * r] != all[0] || all[2 * r + 1] != all[1]) return false;
  return true;
}

// Every learnable tensor and both Adams' moments bitwise equal; the batch-norm running
// statistics are not compared (docs/training.md: they follow each rank's own micro-batches).
void expect_same_trained_state(const fs::path& a_file, const fs::path& b_file) {
  const SafeTensors a = read_safetensors(a_file);
  const SafeTensors b = read_safetensors(b_file);
  ASSERT_EQ(a.tensors.size(), b.tensors.size());
  size_t compared = 0;
  for (const auto& [name, t] : a.tensors) {
    ASSERT_TRUE(b.tensors.count(name)) << name;
    if (name.find("running_") != std::string::npos) continue;
    ++compared;
    EXPECT_EQ(0, std::memcmp(t.data.data(), b.tensors.at(name).data.data(), t.data.size() * 4)) << name;
  }
  EXPECT_GT(compared, 100u);
  for (const char* key : {"adam.geometry.step", "adam.flow.step"})  // checkpoints only
    if (a.metadata.count(key)) {
      EXPECT_EQ(a.metadata.at(key), b.metadata.at(key)) << key;
    }
}

// A checkpoint serves inference in one process: DepthNet on an image gives depths in range.
void expect_checkpoint_infers(const fs::path& checkpoint, const nets::ModelConfig& config) {
  nets::Model m(ctx(), config);
  m.load(checkpoint);
  Graph g(ctx());
  const Tensor image = g.input(Shape{1, 3, config.height, config.width}, "image");
  const Tensor depth = m.depth().forward(g, image, nets::Mode::Infer).depth[0];
  g.fetch(depth);
  g.set_input(image, std::vector<float>(size_t(3 * config.height * config.width), 0.5f));
  g.run();
  const std::vector<float> d = g.read(depth);
  ASSERT_FALSE(d.empty());
  for (float v : d) ASSERT_TRUE(v >= config.min_depth && v <= config.max_depth) << v;
}

// In a test, root-only checks never ASSERT in the test body itself: an early return would skip
// the barrier the other rank waits in (helpers like the ones above may).

TEST(TwoRanks, WeightsStayBitwiseEqualAfterEveryStepAndTheLossFalls) {
  TrainConfig c = micro_config();
  c.depth_motion.steps = 12;
  c.depth_motion.batch = 2;
  c.schedule.log_every = 4;
  c.flow.steps = 4;  // the other parameter set and a stage boundary
  c.flow.lr = 1e-3f;
  const fs::path out = run_dir("equal");
  TrainOptions o = options(out, &comm());
  int64_t checked = 0, differing = 0;
  o.after_step = [&](int64_t, nets::Model& m) {
    ++checked;
    if (!same_weights_on_every_rank(m)) ++differing;
  };
  const TrainResult r = train(ctx(), c, o);
  EXPECT_TRUE(r.finished);
  EXPECT_EQ(checked, 16);
  EXPECT_EQ(differing, 0);
  if (comm().root()) {  // the depth_motion windows of rank 0's log: the mean over both ranks
    std::ifstream in(out / "metrics.jsonl");
    std::string line;
    std::vector<double> losses;
    int windows = 0;  // one line per window: rank 0 alone writes
    while (std::getline(in, line)) {
      const nlohmann::json j = nlohmann::json::parse(line);
      windows += j["event"] == "train";
      if (j["event"] != "train" || j["stage"] != "depth_motion") continue;
      EXPECT_EQ(j["ranks"], 2);
      EXPECT_EQ(j["global_batch"], 2 * c.depth_motion.batch);
      EXPECT_GE(j["allreduce_ms"].get<double>(), 0.0);
      losses.push_back(j["loss"]);
    }
    EXPECT_EQ(windows, 4);
    EXPECT_EQ(losses.size(), 3u);
    if (!losses.empty()) {
      EXPECT_LT(losses.back(), losses.front());
    }
  }
  comm().barrier();
}

TEST(TwoRanks, EqualOneRankAccumulatingTheSameMicroBatches) {
  TrainConfig c = micro_config();
  c.depth_motion.steps = 5;
  c.flow.steps = 3;
  c.flow.lr = 1e-3f;
  const fs::path two = run_dir("two_ranks");
  EXPECT_TRUE(train(ctx(), c, options(two, &comm())).finished);
  const fs::path one = run_dir("one_rank_accumulating");
  if (comm().root()) {  // rank 0 alone, one process: 2 micro-batches of the same batch per step
    TrainConfig k = c;
    k.train.grad_accumulation = 2;
    dist::LocalCommunicator alone;
    EXPECT_TRUE(train(ctx(), k, options(one, &alone)).finished);
    const fs::path a = list_checkpoints(two).back(), b = list_checkpoints(one).back();
    EXPECT_EQ(a.filename(), b.filename());
    expect_same_trained_state(a, b);
  }
  comm().barrier();
}

TEST(TwoRanks, ResumeIsBitwiseExactAndNeedsTheSameRanks) {
  TrainConfig c = micro_config();
  c.depth_motion.steps = 4;
  c.flow.steps = 4;
  c.flow.lr = 1e-3f;
  c.schedule.checkpoint_every = 3;
  const fs::path straight = run_dir("straight");
  EXPECT_TRUE(train(ctx(), c, options(straight, &comm())).finished);
  const fs::path split = run_dir("split");
  TrainOptions first = options(split, &comm());
  first.max_steps = 6;  // inside the flow stage
  EXPECT_FALSE(train(ctx(), c, first).finished);
  TrainOptions second = options(split, &comm());
  second.resume = true;
  const TrainResult r = train(ctx(), c, second);
  EXPECT_TRUE(r.finished);
  EXPECT_EQ(r.steps_done, 8);
  if (comm().root()) {
    expect_same_trained_state(straight / "model.safetensors", split / "model.safetensors");
    const SafeTensors a = read_safetensors(straight / "model.safetensors");
    const SafeTensors b = read_safetensors(split / "model.safetensors");
    for (const auto& [name, t] : a.tensors)  // rank 0's running statistics too
      EXPECT_EQ(0, std::memcmp(t.data.data(), b.tensors.at(name).data.data(), t.data.size() * 4)) << name;

    // One process may not resume it: the global batch would change.
    dist::LocalCommunicator alone;
    TrainOptions one = options(split, &alone);
    one.resume = true;
    try {
      train(ctx(), c, one);
      ADD_FAILURE() << "a 1-rank resume of a 2-rank run was accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("written by a run of 2 ranks, this run has 1"), std::string::npos) << e.what();
    }
    expect_checkpoint_infers(list_checkpoints(split).back(), c.model);
  }
  comm().barrier();
}

TEST(TwoRanks, NonFiniteLossStopsBothRanksWithOneMessage) {
  TrainConfig c = micro_config();
  c.depth_motion.steps = 6;
  c.depth_motion.lr = std::numeric_limits<float>::max();  // the first update overflows every weight
  c.schedule.checkpoint_every = 1;
  c.schedule.keep_checkpoints = 10;
  const fs::path out = run_dir("nonfinite");
  std::string message;
  bool reporter = false;
  try {
    train(ctx(), c, options(out, &comm()));
  } catch (const RunStopped& e) {
    message = e.what();
    reporter = e.reporter();
  }
  // "rank 0, step S: non-finite loss term '...' ... the last good checkpoint is .../step_<S-1>"
  EXPECT_EQ(message.rfind("rank 0, step ", 0), 0u) << message;
  const int64_t failed = message.empty() ? 0 : std::stoll(message.substr(13));
  EXPECT_GE(failed, 2);
  EXPECT_NE(message.find(": non-finite loss term '"), std::string::npos) << message;
  char last_good[64];
  std::snprintf(last_good, sizeof last_good, "step_%08lld.safetensors", static_cast<long long>(failed - 1));
  EXPECT_NE(message.find(last_good), std::string::npos) << message;
  EXPECT_EQ(reporter, comm().root());
  const double mine[1] = {double(message.size())};
  const std::vector<double> all = comm().allgather(mine);
  EXPECT_EQ(all[0], all[1]);  // both ranks stop with the same message
  if (comm().root()) {
    const auto files = list_checkpoints(out);  // the steps before the failing one, none after
    EXPECT_EQ(int64_t(files.size()), failed - 1);
    for (const fs::path& f : files) EXPECT_NO_THROW(read_safetensors(f)) << f;
  }
  comm().barrier();
}

// A validation message fails the run, as in every other suite (gtest cannot fail a test that
// has ended: it prints with the test's name and the exit code says it).
bool g_validation_failed = false;
class ValidationListener : public ::testing::EmptyTestEventListener {
  void OnTestEnd(const ::testing::TestInfo& info) override {
    for (const auto& m : g_ctx->take_validation_messages()) {
      std::fprintf(stderr, "VALIDATION FAILURE in %s.%s: %s\n", info.test_suite_name(), info.name(), m.c_str());
      g_validation_failed = true;
    }
  }
};

}  // namespace
}  // namespace epc::train

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  using namespace epc::train;
  const char* rank_env = std::getenv("OMPI_COMM_WORLD_RANK");
  if (!rank_env) {
    std::fprintf(stderr, "test_mpi_train: run it under mpirun -np 2\n");
    return 1;
  }
  g_base = fs::temp_directory_path() / ("epc_test_mpi_" + std::to_string(::getppid()));
  if (std::string(rank_env) == "0") {  // before MPI_Init: no fork inside MPI
    fs::remove_all(g_base);
    const std::string cmd = std::string(EPC_SYNTH_EXE) + " --out " + (g_base / "data").string() +
                            " --width 128 --height 64 --sequences 3 --frames 12 --kitti2015-pairs 0 --ss 1 > /dev/null";
    if (std::system(cmd.c_str()) != 0) std::fprintf(stderr, "test_mpi_train: epc-synth failed: %s\n", cmd.c_str());
  }
  auto comm = std::make_unique<epc::dist::MpiCommunicator>(&argc, &argv);
  g_comm = comm.get();
  comm->barrier();  // the data is written
  ::testing::InitGoogleTest(&argc, argv);
  if (comm->size() != 2) {
    std::fprintf(stderr, "test_mpi_train: needs 2 ranks, has %d\n", comm->size());
    return 1;
  }
  int rc = 1;
  {
    epc::ContextOptions o = epc::ContextOptions::from_env();
    o.validation = true;
    epc::Context ctx(o);
    g_ctx = &ctx;
    ::testing::UnitTest::GetInstance()->listeners().Append(new ValidationListener);
    rc = RUN_ALL_TESTS() != 0 || g_validation_failed ? 1 : 0;
    g_ctx = nullptr;
  }
  comm->barrier();
  if (comm->root()) fs::remove_all(g_base);
  return rc;
}
