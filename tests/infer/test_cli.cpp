// epc-infer end to end on the real KITTI samples of EPC_SHARED_DATA_DIR, and its answers to
// bad input: a non-zero exit and a message that names the problem, never a crash.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <sys/wait.h>

#include <nlohmann/json.hpp>

#include "data/kitti_io.hpp"
#include "engine/checkpoint.hpp"
#include "tests/infer/infer_test_util.hpp"

namespace fs = std::filesystem;

namespace epc::infer {
namespace {

#ifdef EPC_INFER_EXE
const fs::path kShared = EPC_SHARED_DATA_DIR;

struct Result {
  int rc = -1;
  std::string out, err;
};

std::string slurp(const fs::path& f) {
  std::ifstream in(f);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

class InferCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::TempDir("cli");
    test::make_checkpoint(*dir_ / "tiny.safetensors");
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static std::string checkpoint() { return (*dir_ / "tiny.safetensors").string(); }
  // Runs epc-infer with validation on; stdout is a file, so progress comes as plain lines.
  static Result run(const std::string& args) {
    static int n = 0;
    const fs::path out = *dir_ / ("stdout" + std::to_string(n)), err = *dir_ / ("stderr" + std::to_string(n));
    ++n;
    const std::string cmd = "EPC_VALIDATION=1 '" + std::string(EPC_INFER_EXE) + "' " + args + " >'" + out.string() +
                            "' 2>'" + err.string() + "'";
    const int status = std::system(cmd.c_str());
    Result r;
    r.rc = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
    r.out = slurp(out);
    r.err = slurp(err);
    return r;
  }
  static test::TempDir* dir_;
};
test::TempDir* InferCli::dir_ = nullptr;

TEST_F(InferCli, KittiRawSequenceEndToEnd) {
  const fs::path out = *dir_ / "raw";
  const Result r = run("--checkpoint '" + checkpoint() + "' --input '" + (kShared / "kitti_raw_tiny").string() +
                       "' --out '" + out.string() + "' --size 128x64 --batch 4");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(r.err.find("validation"), std::string::npos) << r.err;
  EXPECT_NE(r.out.find("frame 7/7"), std::string::npos) << r.out;  // plain progress lines off a terminal
  for (int f = 0; f < 7; ++f) {
    const std::string key = "2011_09_26_drive_0023_sync_000000000" + std::to_string(f);
    const data::ScalarMap depth = data::read_kitti_scalar_png(out / "depth" / (key + ".png"));
    EXPECT_EQ(depth.width, 1242);
    EXPECT_EQ(depth.height, 375);
    EXPECT_EQ(fs::exists(out / "flow" / (key + ".png")), f < 6) << key;
  }
  const data::FlowMap flow = data::read_kitti_flow_png(out / "flow/2011_09_26_drive_0023_sync_0000000003.png");
  EXPECT_EQ(flow.width, 1242);
  const auto poses = data::read_kitti_poses(out / "poses.txt");
  ASSERT_EQ(poses.size(), 7u);
  EXPECT_EQ(poses[0].matrix(), Eigen::Matrix4d::Identity());
  std::ifstream in(out / "summary.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["frames"].size(), 7u);
  EXPECT_EQ(j["input"]["kind"], "kitti-raw");
  EXPECT_EQ(j["batch"], 4);
  EXPECT_EQ(j["replays"]["depth"], 2);  // 7 frames, batch 4: the graphs replay, never re-record
}

TEST_F(InferCli, Kitti2015EndToEnd) {
  const fs::path out = *dir_ / "k15";
  const Result r = run("-c '" + checkpoint() + "' -i '" + (kShared / "kitti2015_tiny").string() + "' -o '" +
                       out.string() + "' --size 128x64 --batch 2 --ply");
  ASSERT_EQ(r.rc, 0) << r.err;
  for (const char* key : {"000001_10", "000002_10", "000003_10"}) {
    SCOPED_TRACE(key);
    const std::string k = key;
    EXPECT_EQ(data::read_kitti_scalar_png(out / "disp" / (k + ".png")).width, 1242);
    EXPECT_EQ(data::read_kitti_scalar_png(out / "disp_next" / (k + ".png")).height, 375);
    EXPECT_EQ(data::read_kitti_flow_png(out / "flow" / (k + ".png")).width, 1242);
    EXPECT_EQ(data::read_obj_map_png(out / "mask" / (k + ".png")).width, 1242);
    EXPECT_TRUE(fs::is_regular_file(out / "cloud" / (k + ".ply")));
  }
  // 000046 has no _11: depth outputs only. No output for the _11 frames themselves.
  EXPECT_TRUE(fs::is_regular_file(out / "depth/000046_10.png"));
  EXPECT_FALSE(fs::exists(out / "flow/000046_10.png"));
  EXPECT_FALSE(fs::exists(out / "depth/000001_11.png"));
  EXPECT_EQ(data::read_kitti_poses(out / "poses.txt").size(), 4u);
}

TEST_F(InferCli, BadInputsFailWithAMessage) {
  const std::string ck = checkpoint(), out = (*dir_ / "bad_out").string();
  const std::string image = (kShared / "kitti2015_tiny/training/image_2/000001_10.png").string();
  auto expect_error = [&](const std::string& args, const std::string& text) {
    const Result r = run(args);
    EXPECT_EQ(r.rc, 1) << args << "\n" << r.err;
    EXPECT_NE(r.err.find("epc-infer: error:"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(text), std::string::npos) << "expected '" << text << "' in: " << r.err;
  };
  expect_error("-c '" + ck + "' -i /nonexistent/frame.png -o '" + out + "'", "file not found");
  std::ofstream(*dir_ / "garbage.mp4") << "not a video, only some bytes";
  expect_error("-c '" + ck + "' -i '" + (*dir_ / "garbage.mp4").string() + "' -o '" + out + "'", "garbage.mp4");
  std::ofstream(*dir_ / "picture.bmp") << "BM";
  expect_error("-c '" + ck + "' -i '" + (*dir_ / "picture.bmp").string() + "' -o '" + out + "'", "unsupported");
  expect_error("-c '" + ck + "' -i '" + image + "' -o '" + out + "' --size 100x64", "multiples of 64");
  expect_error("-c /nonexistent.safetensors -i '" + image + "' -o '" + out + "'", "file not found");
  // A checkpoint whose configuration names another network than its weights.
  SafeTensors st = read_safetensors(ck);
  nets::ModelConfig other = test::tiny_config();
  other.flow_width = 0.5;
  st.metadata[nets::kModelMetadataKey] = nets::to_json(other).dump();
  write_safetensors(*dir_ / "other.safetensors", st);
  expect_error("-c '" + (*dir_ / "other.safetensors").string() + "' -i '" + image + "' -o '" + out + "'", "flow.");
}

#else
TEST(InferCli, NeedsTheApp) { GTEST_SKIP() << "epc-infer was not built"; }
#endif

}  // namespace
}  // namespace epc::infer
