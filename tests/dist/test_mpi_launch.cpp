// epc-train under mpirun end to end (ctest label mpi): two ranks train, rank 0 writes; one rank
// killed mid-run makes the job exit non-zero within a bounded time with a message naming it,
// leaves every checkpoint readable, and the run resumes on two ranks.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/checkpoint.hpp"
#include "train/checkpoints.hpp"

namespace epc::train {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

fs::path temp_dir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("epc_test_mpi_launch_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

std::string read_text(const fs::path& f) {
  std::ifstream in(f);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// mpirun -np 2 epc-train ARGS, stdout and stderr into files; returns the pid.
pid_t launch(const std::vector<std::string>& args, const fs::path& out, const fs::path& err) {
  std::vector<std::string> argv{EPC_MPIEXEC, "-np", "2", "--oversubscribe"};
  if (::geteuid() == 0) argv.push_back("--allow-run-as-root");
  argv.push_back(EPC_TRAIN_EXE);
  argv.insert(argv.end(), args.begin(), args.end());
  const pid_t pid = ::fork();
  if (pid == 0) {
    if (!std::freopen(out.c_str(), "w", stdout) || !std::freopen(err.c_str(), "w", stderr)) ::_exit(127);
    std::vector<char*> c;
    for (auto& a : argv) c.push_back(a.data());
    c.push_back(nullptr);
    ::execv(c[0], c.data());
    ::_exit(127);
  }
  return pid;
}

// The exit status of pid, or nothing if it has not ended within `limit`.
std::optional<int> wait_for(pid_t pid, std::chrono::seconds limit) {
  const auto end = Clock::now() + limit;
  while (Clock::now() < end) {
    int status = 0;
    if (::waitpid(pid, &status, WNOHANG) == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return std::nullopt;
}

// The epc-train process of MPI rank `rank` whose command line names `run`.
std::optional<pid_t> rank_process(int rank, const fs::path& run) {
  const std::string want = "OMPI_COMM_WORLD_RANK=" + std::to_string(rank);
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::string cmdline = read_text(e.path() / "cmdline"), environ = read_text(e.path() / "environ");
    for (char& ch : cmdline) ch = ch == '\0' ? ' ' : ch;
    if (cmdline.find(EPC_TRAIN_EXE) != 0 || cmdline.find(run.string()) == std::string::npos) continue;
    size_t at = 0;
    while ((at = environ.find(want, at)) != std::string::npos) {
      const bool starts = at == 0 || environ[at - 1] == '\0';
      const size_t end = at + want.size();
      if (starts && (end == environ.size() || environ[end] == '\0')) return pid_t(std::stol(name));
      at = end;
    }
  }
  return std::nullopt;
}

fs::path write_config(const fs::path& dir, int steps) {
  const fs::path f = dir / "two_ranks.yaml";
  std::ofstream(f) << "name: two_ranks\n"
                      "model: {height: 64, width: 128, depth_width: 0.25, motion_width: 0.25, flow_width: 0.25, min_depth: 0.5}\n"
                      "data: {val_drives: [2000_01_01/2000_01_01_drive_0003_sync], val_frames: 2, threads: 1}\n"
                      "stages:\n"
                      "  depth_motion: {steps: " << steps << ", batch: 2}\n"
                      "  flow: {steps: 0}\n"
                      "  hmp: {steps: 0}\n"
                      "schedule: {log_every: 1, checkpoint_every: 2, keep_checkpoints: 2, validate_every: 1000, summary_png: false}\n";
  return f;
}

TEST(MpiLaunch, AKilledRankStopsTheJobAndLeavesTheCheckpointsIntact) {
  const fs::path dir = temp_dir("kill");
  const std::string synth = std::string(EPC_SYNTH_EXE) + " --out " + (dir / "data").string() +
                            " --width 128 --height 64 --sequences 3 --frames 12 --kitti2015-pairs 0 --ss 1 > /dev/null";
  ASSERT_EQ(std::system(synth.c_str()), 0);
  const fs::path config = write_config(dir, 1000), run = dir / "run";
  const std::vector<std::string> args{"--config", config.string(), "--data", (dir / "data").string(), "--out",
                                      run.string()};
  const pid_t job = launch(args, dir / "out1.txt", dir / "err1.txt");
  // Wait for the second checkpoint (rank 0 wrote, both ranks trained four steps).
  const auto start = Clock::now();
  while (list_checkpoints(run).size() < 2 && Clock::now() - start < std::chrono::seconds(300)) {
    ASSERT_FALSE(wait_for(job, std::chrono::seconds(1)).has_value()) << read_text(dir / "err1.txt");
  }
  ASSERT_EQ(list_checkpoints(run).size(), 2u) << read_text(dir / "err1.txt");
  const std::optional<pid_t> victim = rank_process(1, run);
  ASSERT_TRUE(victim.has_value());
  const auto killed = Clock::now();
  ASSERT_EQ(::kill(*victim, SIGKILL), 0);
  const std::optional<int> rc = wait_for(job, std::chrono::seconds(60));
  ASSERT_TRUE(rc.has_value()) << "the surviving rank did not stop within 60 s";
  EXPECT_NE(*rc, 0);
  EXPECT_LT(Clock::now() - killed, std::chrono::seconds(60));
  const std::string err = read_text(dir / "err1.txt");
  EXPECT_NE(err.find("rank 1"), std::string::npos) << err;
  EXPECT_NE(err.find("signal 9"), std::string::npos) << err;
  EXPECT_FALSE(rank_process(0, run).has_value());  // no rank left behind
  // Rank 0 alone wrote; every checkpoint left is whole.
  const auto files = list_checkpoints(run);
  ASSERT_FALSE(files.empty());
  for (const fs::path& f : files) EXPECT_NO_THROW(read_safetensors(f)) << f;
  EXPECT_TRUE(fs::exists(run / "metrics.jsonl"));

  // The run resumes on two ranks from its last checkpoint and goes two steps further.
  const int64_t last = std::stoll(read_safetensors(files.back()).metadata.at("epc.train.global_step"));
  std::vector<std::string> resume = args;
  resume.insert(resume.end(), {"--resume", "--steps", std::to_string(last + 2)});
  const pid_t again = launch(resume, dir / "out2.txt", dir / "err2.txt");
  const std::optional<int> rc2 = wait_for(again, std::chrono::seconds(300));
  ASSERT_TRUE(rc2.has_value());
  EXPECT_EQ(*rc2, 0) << read_text(dir / "err2.txt");
  const std::string out = read_text(dir / "out2.txt");
  EXPECT_NE(out.find("MPI, 2 ranks on 1 node"), std::string::npos) << out;
  EXPECT_NE(out.find(std::to_string(last + 2) + " steps, stopped early"), std::string::npos) << out;
  std::ifstream metrics(run / "metrics.jsonl");
  std::string line, last_line;
  while (std::getline(metrics, line)) last_line = line;
  const nlohmann::json j = nlohmann::json::parse(last_line);
  EXPECT_EQ(j["global_step"], last + 2);
  EXPECT_EQ(j["ranks"], 2);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace epc::train
