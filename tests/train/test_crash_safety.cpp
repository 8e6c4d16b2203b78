// Crash safety of epc-train: killed with SIGKILL inside a step, while writing a checkpoint and
// during validation (the points of engine/fault_injection.hpp), each time resumed, the run ends
// with bitwise the weights and the same metrics lines as an uninterrupted one; a full disk while
// writing a checkpoint is an error naming the file, and the previous checkpoint stays loadable
// and resumes. Each epc-train process costs its start and the recording of its step graph, so
// the runs are few and the stage is one.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/checkpoint.hpp"
#include "engine/error.hpp"
#include "tests/train/train_fixtures.hpp"
#include "train/checkpoints.hpp"
#include "train/config.hpp"

extern char** environ;

namespace epc::train {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace test_fixtures;

std::string read_text(const fs::path& f) {
  std::ifstream in(f);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// How a process ended.
struct Exit {
  bool killed = false;  // by SIGKILL
  int code = -1;        // the exit status when it exited
};

// epc-train ARGS with the variables of `env` added, stdout and stderr into `log`.
Exit run_train(const std::vector<std::string>& args, const std::map<std::string, std::string>& env, const fs::path& log) {
  std::vector<std::string> argv{EPC_TRAIN_EXE}, envp;
  argv.insert(argv.end(), args.begin(), args.end());
  for (char** e = environ; *e; ++e) {
    const std::string v = *e;
    if (!env.count(v.substr(0, v.find('=')))) envp.push_back(v);
  }
  for (const auto& [k, v] : env) envp.push_back(k + "=" + v);
  std::vector<char*> a, e;  // made before fork: the child only calls async-signal-safe functions
  for (auto& s : argv) a.push_back(s.data());
  for (auto& s : envp) e.push_back(s.data());
  a.push_back(nullptr);
  e.push_back(nullptr);
  const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) ADD_FAILURE() << "cannot write " << log;
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    ::execve(a[0], a.data(), e.data());
    ::_exit(127);
  }
  ::close(fd);
  int status = 0;
  ::waitpid(pid, &status, 0);
  Exit x;
  x.killed = WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL;
  if (WIFEXITED(status)) x.code = WEXITSTATUS(status);
  return x;
}

// Six depth_motion steps, a checkpoint every two (all kept), a validation every three, one
// metrics line per step.
TrainConfig crash_config() {
  TrainConfig c = micro_config();
  c.depth_motion.steps = 6;
  c.flow.steps = c.hmp_stage.steps = 0;
  c.schedule.log_every = 1;
  c.schedule.checkpoint_every = 2;
  c.schedule.keep_checkpoints = 10;
  c.schedule.validate_every = 3;
  return c;
}

// A run folder trained by epc-train with crash_config().
class CrashSafety : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(temp_dir("crash"));
    // JSON is YAML: the config file is the configuration itself, every default filled in.
    std::ofstream(*dir_ / "crash.yaml") << to_json(crash_config()).dump(2) << "\n";
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
  }
  static std::vector<std::string> args(const fs::path& run) {
    return {"--config", (*dir_ / "crash.yaml").string(), "--data", synthetic_data().string(), "--out", run.string(),
            "--quiet"};
  }
  static std::vector<std::string> resume(const fs::path& run) {
    std::vector<std::string> a = args(run);
    a.push_back("--resume");
    return a;
  }
  static fs::path checkpoint(const fs::path& run, int step) {
    char name[64];
    std::snprintf(name, sizeof name, "step_%08d.safetensors", step);
    return run / "checkpoints" / name;
  }
  static inline fs::path* dir_ = nullptr;
};

// The files of `run`'s checkpoint folder that are not checkpoints (the lock aside).
std::vector<std::string> other_files(const fs::path& run) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(run / "checkpoints")) {
    const std::string n = e.path().filename().string();
    if (n != ".lock" && !(n.starts_with("step_") && n.ends_with(".safetensors"))) out.push_back(n);
  }
  return out;
}

// (event, global_step) of every metrics line but the baseline.
std::vector<std::pair<std::string, int64_t>> metrics_lines(const fs::path& run) {
  std::vector<std::pair<std::string, int64_t>> out;
  std::ifstream in(run / "metrics.jsonl");
  std::string line;
  while (std::getline(in, line)) {
    const json j = json::parse(line);
    if (j.contains("global_step")) out.emplace_back(j["event"], j["global_step"]);
  }
  return out;
}

TEST_F(CrashSafety, KilledAnywhereAndResumedEndsBitwiseAsAnUninterruptedRun) {
  const fs::path straight = *dir_ / "straight";
  const Exit done = run_train(args(straight), {}, *dir_ / "straight.log");
  ASSERT_EQ(done.code, 0) << read_text(*dir_ / "straight.log");

  const fs::path run = *dir_ / "killed";
  struct Kill {
    std::string at;
    int last_checkpoint;  // the newest whole checkpoint after the kill
  };
  // Each run resumes the one before (the first starts the folder): killed inside step 3 (the
  // checkpoint of step 2 stays), while writing the checkpoint of step 4 (that of step 2 stays and
  // is resumed), and in the validation of step 6 (before its checkpoint: resumed from step 4).
  const std::vector<Kill> kills{{"step:3", 2}, {"write:step_00000004.safetensors", 2}, {"validation:6", 4}};
  for (size_t i = 0; i < kills.size(); ++i) {
    SCOPED_TRACE(kills[i].at);
    const fs::path log = *dir_ / ("killed_" + std::to_string(i) + ".log");
    const Exit x = run_train(i == 0 ? args(run) : resume(run), {{"EPC_TEST_KILL_AT", kills[i].at}}, log);
    ASSERT_TRUE(x.killed) << "not killed (exit status " << x.code << "): " << read_text(log);
    const auto files = list_checkpoints(run);
    ASSERT_FALSE(files.empty());
    EXPECT_EQ(files.back(), checkpoint(run, kills[i].last_checkpoint));
    for (const fs::path& f : files) EXPECT_NO_THROW(read_safetensors(f)) << f;
    if (kills[i].at.starts_with("write:")) {  // the killed write left its temporary behind
      const std::vector<std::string> left = other_files(run);
      ASSERT_EQ(left.size(), 1u);
      EXPECT_TRUE(left[0].starts_with("step_00000004.safetensors.tmp.")) << left[0];
    }
    EXPECT_FALSE(fs::exists(run / "model.safetensors"));
  }
  const Exit x = run_train(resume(run), {}, *dir_ / "killed_last.log");
  ASSERT_EQ(x.code, 0) << read_text(*dir_ / "killed_last.log");
  EXPECT_TRUE(other_files(run).empty());  // the temporary of the killed write is gone
  for (const auto& e : fs::directory_iterator(run))
    EXPECT_EQ(e.path().filename().string().find(".tmp."), std::string::npos) << e.path();

  expect_same_weights(checkpoint(straight, 6), checkpoint(run, 6));
  expect_same_weights(straight / "model.safetensors", run / "model.safetensors");
  EXPECT_EQ(list_checkpoints(straight).size(), list_checkpoints(run).size());
  // The resumed runs logged each step and validation once, as the uninterrupted one did.
  const auto lines = metrics_lines(run);
  EXPECT_EQ(lines, metrics_lines(straight));
  EXPECT_EQ(std::count(lines.begin(), lines.end(), std::pair<std::string, int64_t>("validation", 6)), 1);
}

TEST_F(CrashSafety, AFullDiskWhileWritingACheckpointNamesTheFileAndKeepsThePreviousOne) {
  const fs::path run = *dir_ / "full";
  const fs::path log = *dir_ / "full.log";
  std::vector<std::string> four = args(run);
  four.insert(four.end(), {"--steps", "4"});
  const Exit x = run_train(four, {{"EPC_TEST_FAIL_WRITE", "step_00000004.safetensors"}}, log);
  EXPECT_FALSE(x.killed);
  EXPECT_EQ(x.code, 1);
  const std::string err = read_text(log);
  const std::string expected = "epc-train: " + checkpoint(run, 4).string() +
                               ": write failed: No space left on device (the last checkpoint, " +
                               checkpoint(run, 2).string() + ", is unchanged)\n";
  EXPECT_NE(err.find(expected), std::string::npos) << err;
  EXPECT_EQ(list_checkpoints(run), std::vector<fs::path>{checkpoint(run, 2)});
  EXPECT_TRUE(other_files(run).empty());  // no temporary left behind
  EXPECT_EQ(read_safetensors(checkpoint(run, 2)).metadata.at("epc.train.global_step"), "2");
  // With the disk freed the run resumes from step 2 and writes the checkpoint of step 4.
  four.push_back("--resume");
  const Exit again = run_train(four, {}, *dir_ / "full_resumed.log");
  ASSERT_EQ(again.code, 0) << read_text(*dir_ / "full_resumed.log");
  EXPECT_EQ(list_checkpoints(run), (std::vector<fs::path>{checkpoint(run, 2), checkpoint(run, 4)}));
}

TEST(RunFolder, HasOneWriterAtATime) {
  const fs::path run = temp_dir("lock");
  const TrainConfig c = micro_config();
  {
    Checkpoints writer(run, c);
    std::ofstream(run / "checkpoints" / "step_00000002.safetensors.tmp.99") << "cut short";
    try {
      Checkpoints second(run, c);
      ADD_FAILURE() << "a second writer opened the folder";
    } catch (const Error& e) {
      EXPECT_EQ(std::string(e.what()), (run / "checkpoints" / ".lock").string() +
                                           ": another process is training into " + run.string());
    }
    EXPECT_NO_THROW(Checkpoints(run, c, 2, false));  // a rank that does not write takes no lock
    EXPECT_TRUE(fs::exists(run / "checkpoints" / "step_00000002.safetensors.tmp.99"));  // nor cleans
  }
  Checkpoints again(run, c);  // released with its holder; the next writer removes the temporary
  EXPECT_FALSE(fs::exists(run / "checkpoints" / "step_00000002.safetensors.tmp.99"));
  fs::remove_all(run);
}

}  // namespace
}  // namespace epc::train
