// epc-eval as a user runs it (EPC_EVAL_EXE): the table, --json, and failures that name the file.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sys/wait.h>

#include "tests/eval/eval_fixtures.hpp"

#ifdef EPC_EVAL_EXE
namespace {

using namespace epc::eval::test;

struct CliRun {
  int exit_code = -1;
  std::string output;  // stdout and stderr
};

CliRun run(const std::string& args) {
  CliRun r;
  const std::string cmd = std::string(EPC_EVAL_EXE) + " " + args + " 2>&1";
  FILE* pipe = ::popen(cmd.c_str(), "r");
  if (!pipe) return r;
  std::array<char, 4096> buf{};
  size_t n = 0;
  while ((n = std::fread(buf.data(), 1, buf.size(), pipe)) > 0) r.output.append(buf.data(), n);
  const int status = ::pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

TEST(EvalCli, DepthTableAndJson) {
  TempDir dir;
  write_kitti2015_gt(dir.path / "gt");
  write_perfect_predictions(dir.path / "pred");
  const fs::path json = dir.path / "out.json";
  const CliRun r = run("depth --gt " + (dir.path / "gt").string() + " --pred " + (dir.path / "pred").string() +
                    " --json " + json.string() + " --method EPC");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("Abs Rel"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("test gt mean"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("EPC fg"), std::string::npos) << r.output;
  std::ifstream in(json);
  const auto j = nlohmann::json::parse(in);
  EXPECT_EQ(j["command"], "depth");
  EXPECT_EQ(j["depth"]["all"]["images"], 2);
  EXPECT_DOUBLE_EQ(j["depth"]["all"]["abs_rel"].get<double>(), 0.0);
  EXPECT_EQ(j["depth"]["fg"]["pixels"], 24);
}

TEST(EvalCli, SceneFlowSegAndPose) {
  TempDir dir;
  write_kitti2015_gt(dir.path / "gt");
  write_perfect_predictions(dir.path / "pred");
  const CliRun sf = run("sceneflow --gt " + (dir.path / "gt").string() + " --pred " + (dir.path / "pred").string() +
                     " --json " + (dir.path / "sf.json").string());
  ASSERT_EQ(sf.exit_code, 0) << sf.output;
  EXPECT_NE(sf.output.find("SF-all"), std::string::npos) << sf.output;
  std::ifstream in(dir.path / "sf.json");
  EXPECT_EQ(nlohmann::json::parse(in)["sceneflow"]["sf"]["all"]["outliers"], 0);
  const CliRun seg = run("seg --gt " + (dir.path / "gt").string() + " --pred " + (dir.path / "pred").string());
  ASSERT_EQ(seg.exit_code, 0) << seg.output;
  EXPECT_NE(seg.output.find("mean IoU"), std::string::npos) << seg.output;

  std::vector<Eigen::Isometry3d> poses;
  for (int i = 0; i < 6; ++i) poses.emplace_back(Eigen::Translation3d(0, 0, double(i)));
  epc::data::write_kitti_poses(dir.path / "gt_poses.txt", poses);
  epc::data::write_kitti_poses(dir.path / "pred" / "poses.txt", poses);
  const CliRun pose = run("pose --gt " + (dir.path / "gt_poses.txt").string() + " --pred " + (dir.path / "pred").string());
  ASSERT_EQ(pose.exit_code, 0) << pose.output;
  EXPECT_NE(pose.output.find("ATE"), std::string::npos) << pose.output;
}

TEST(EvalCli, SceneFlowNamesTheInvalidPixelRuleInTableAndJson) {
  TempDir dir;
  write_sparse_case(dir.path);  // D1: 5 of 18 outliers filled, 12 stored (test_background_interpolation.cpp)
  const std::string args = "sceneflow --gt " + (dir.path / "gt").string() + " --pred " + (dir.path / "pred").string() +
                           " --json " + (dir.path / "sf.json").string();
  for (const std::string flag : {"", " --interpolate-background", " --no-interpolate"}) {
    const bool filled = flag != " --no-interpolate";
    const CliRun r = run(args + flag);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find(filled ? "filled by background interpolation (KITTI devkit)" : "scored as stored (0)"),
              std::string::npos)
        << r.output;
    std::ifstream in(dir.path / "sf.json");
    const auto j = nlohmann::json::parse(in)["sceneflow"];
    EXPECT_EQ(j["interpolate_background"], filled) << flag;
    EXPECT_EQ(j["d1"]["all"]["outliers"], filled ? 5 : 12) << flag;
  }
}

TEST(EvalCli, BadInputFailsNamingTheFile) {
  TempDir dir;
  write_kitti2015_gt(dir.path / "gt");
  write_perfect_predictions(dir.path / "pred");
  const std::string gt = (dir.path / "gt").string(), pred = (dir.path / "pred").string();
  // Missing ground truth folder.
  CliRun r = run("depth --gt " + (dir.path / "none").string() + " --pred " + pred);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find((dir.path / "none").string()), std::string::npos) << r.output;
  // Missing prediction file (and --allow-missing).
  const fs::path gone = dir.path / "pred" / "flow" / "000001_10.png";
  fs::remove(gone);
  r = run("sceneflow --gt " + gt + " --pred " + pred);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find(gone.string()), std::string::npos) << r.output;
  r = run("sceneflow --gt " + gt + " --pred " + pred + " --allow-missing");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  // Size mismatch: both files and both sizes.
  const fs::path small = dir.path / "pred" / "depth" / "000000_10.png";
  epc::data::write_kitti_scalar_png(small, {4, 3, std::vector<float>(12, 2.0f)});
  r = run("depth --gt " + gt + " --pred " + pred);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find(small.string()), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("4x3"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("disp_occ_0/000000_10.png"), std::string::npos) << r.output;
  r = run("depth --gt " + gt + " --pred " + pred + " --resize");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  // A corrupt prediction PNG.
  std::ofstream(small) << "not a png";
  r = run("depth --gt " + gt + " --pred " + pred);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find(small.string()), std::string::npos) << r.output;
}

}  // namespace
#endif
