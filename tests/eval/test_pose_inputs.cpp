// `epc-eval pose` on hostile prediction folders (fuzz/eval_pose.cpp): frame numbers too large
// for any sequence, keys with raw bytes. Each must be an epc::Error naming summary.json.
#include <gtest/gtest.h>

#include <functional>
#include <string>

#include "engine/error.hpp"
#include "eval/protocols.hpp"
#include "tests/eval/eval_fixtures.hpp"

namespace epc::eval::test {
namespace {

std::string pose_error(const TempDir& dir, const std::string& summary) {
  std::vector<Eigen::Isometry3d> poses(2, Eigen::Isometry3d::Identity());
  data::write_kitti_poses(dir.path / "gt.txt", poses);
  fs::create_directories(dir.path / "pred");
  data::write_kitti_poses(dir.path / "pred" / "poses.txt", poses);
  write_text(dir.path / "pred" / "summary.json", summary);
  PoseProtocolOptions o;
  o.gt_poses = dir.path / "gt.txt";
  o.pred = dir.path / "pred";
  o.snippet_length = 2;
  try {
    (void)evaluate_pose(o);
  } catch (const Error& e) {
    return e.what();
  }
  ADD_FAILURE() << "accepted: " << summary;
  return {};
}

TEST(PoseInputs, FrameNumbersBeyondAnySequenceAreAnError) {
  TempDir dir;
  // std::stoll threw std::out_of_range (not an epc::Error) on 20 digits, and the largest
  // int64 frame overflowed "previous + 1" in the consecutiveness check.
  for (const std::string n : {"99999999999999999999", "9223372036854775807"}) {
    const std::string msg = pose_error(dir, R"({"frames":[{"key":"a_)" + n + R"("},{"key":"a_1"}]})");
    EXPECT_NE(msg.find((dir.path / "pred" / "summary.json").string()), std::string::npos) << msg;
    EXPECT_NE(msg.find("beyond 10^15"), std::string::npos) << msg;
  }
  // Leading zeros do not count: a KITTI raw key's frame has ten digits.
  const std::string msg = pose_error(dir, R"({"frames":[{"key":"a_0000000000000000000005"},{"key":"a_6"}]})");
  EXPECT_NE(msg.find("are not all in"), std::string::npos) << msg;
}

TEST(PoseInputs, FewerPosesThanOneSnippetIsAnErrorNamingPosesTxt) {
  // fuzz_eval_pose: one predicted pose, named frame 7 by summary.json, snippets of 5; the
  // message named no file ("ATE: 1 poses, fewer than one snippet of 5").
  TempDir dir;
  std::vector<Eigen::Isometry3d> gt(12, Eigen::Isometry3d::Identity());
  data::write_kitti_poses(dir.path / "gt.txt", gt);
  write_text(dir.path / "pred" / "poses.txt", "1 0 0 0.03 0 1 0 0 0 0 1 2.40000005\n\n");
  write_text(dir.path / "pred" / "summary.json", R"({"frames": [{"key": "2011_09_26_drive_00j3_sync_0000000007"}]})");
  PoseProtocolOptions o;
  o.gt_poses = dir.path / "gt.txt";
  o.pred = dir.path / "pred";
  o.snippet_length = 5;
  try {
    (void)evaluate_pose(o);
    ADD_FAILURE() << "accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find((dir.path / "pred" / "poses.txt").string() + ": ATE: 1 poses, fewer than one snippet of 5"),
              std::string::npos)
        << e.what();
  }
}

TEST(PoseInputs, RawBytesOfAKeyAreQuotedEscaped) {
  TempDir dir;
  const std::string msg = pose_error(dir, "{\"frames\":[{\"key\":\"\\u001b[31m\"},{\"key\":\"b\"}]}");
  EXPECT_NE(msg.find("frame key '\\x1b[31m'"), std::string::npos) << msg;
}

}  // namespace
}  // namespace epc::eval::test
