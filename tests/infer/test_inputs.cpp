// Input sources on the shared KITTI samples and synthetic folders: keys, sequences, cameras.
#include <gtest/gtest.h>

#include <fstream>

#include "engine/error.hpp"
#include "infer/inputs.hpp"
#include "tests/infer/infer_test_util.hpp"

namespace fs = std::filesystem;

namespace epc::infer {
namespace {

const fs::path kShared = EPC_SHARED_DATA_DIR;

TEST(Inputs, KittiRawDriveIsOneSequenceWithCalibration) {
  for (const fs::path& p : {kShared / "kitti_raw_tiny", kShared / "kitti_raw_tiny/2011_09_26",
                            kShared / "kitti_raw_tiny/2011_09_26/2011_09_26_drive_0023_sync"}) {
    SCOPED_TRACE(p.string());
    InputOptions o;
    o.path = p;
    const Inputs in = open_inputs(o);
    EXPECT_EQ(in.kind, InputKind::KittiRaw);
    ASSERT_EQ(in.sequences.size(), 1u);
    ASSERT_EQ(in.sequences[0].frames.size(), 7u);
    EXPECT_EQ(in.sequences[0].frames[5].key, "2011_09_26_drive_0023_sync_0000000005");
    const Camera c = resolve_camera(in.sequences[0].frames[0], {}, 1242, 375);
    EXPECT_NEAR(c.k.fx, 721.5377, 1e-3);
    EXPECT_NEAR(c.baseline, 0.5327, 1e-3);
  }
}

TEST(Inputs, KittiRawSplitAddsNeighbours) {
  InputOptions o;
  o.path = kShared / "kitti_raw_tiny";
  o.split_file = kShared / "kitti_raw_tiny/split_kitti_tiny.txt";  // frames 1..5
  const Inputs in = open_inputs(o);
  ASSERT_EQ(in.sequences.size(), 1u);
  const auto& f = in.sequences[0].frames;
  ASSERT_EQ(f.size(), 7u);       // 0 and 6 join as neighbours
  EXPECT_FALSE(f[0].emit());
  EXPECT_TRUE(f[1].emit());
  EXPECT_FALSE(f[6].emit());
  EXPECT_EQ(in.emitted(), 5u);
}

TEST(Inputs, Kitti2015PairsAndLoneFrames) {
  InputOptions o;
  o.path = kShared / "kitti2015_tiny";
  const Inputs in = open_inputs(o);
  EXPECT_EQ(in.kind, InputKind::Kitti2015);
  ASSERT_EQ(in.sequences.size(), 4u);
  EXPECT_EQ(in.sequences[0].frames[0].key, "000001_10");
  ASSERT_EQ(in.sequences[0].frames.size(), 2u);
  EXPECT_FALSE(in.sequences[0].frames[1].emit());  // _11: a neighbour only
  EXPECT_EQ(in.sequences[3].frames.size(), 1u);    // 000046 has no _11
  // The recording day's calibration next to training/ serves every frame.
  EXPECT_NEAR(resolve_camera(in.sequences[1].frames[0], {}, 1242, 375).k.fx, 721.5377, 1e-3);
}

TEST(Inputs, CameraDefaultsScalingAndOverrides) {
  Frame bare;
  const Camera d = resolve_camera(bare, {}, 1000, 300);
  EXPECT_DOUBLE_EQ(d.k.fx, 580.0);
  EXPECT_DOUBLE_EQ(d.k.fy, 576.0);
  EXPECT_DOUBLE_EQ(d.k.cx, 499.5);
  EXPECT_DOUBLE_EQ(d.baseline, kDefaultBaseline);
  Frame calibrated;
  calibrated.intrinsics = data::Intrinsics{700, 700, 600, 180};
  calibrated.calibrated_size = {1200, 360};
  const Camera half = resolve_camera(calibrated, {}, 600, 180);
  EXPECT_DOUBLE_EQ(half.k.fx, 350.0);
  EXPECT_DOUBLE_EQ(half.k.cx, (600 + 0.5) * 0.5 - 0.5);
  CameraOverride user;
  user.fx = 123;
  user.baseline = 0.3;
  const Camera u = resolve_camera(calibrated, user, 1200, 360);
  EXPECT_DOUBLE_EQ(u.k.fx, 123.0);
  EXPECT_DOUBLE_EQ(u.k.fy, 700.0);
  EXPECT_DOUBLE_EQ(u.baseline, 0.3);
}

TEST(Inputs, BadPathsNameTheProblem) {
  test::TempDir dir("inputs_bad");
  auto error_of = [](const fs::path& p, InputKind kind = InputKind::Auto) -> std::string {
    try {
      InputOptions o;
      o.path = p;
      o.kind = kind;
      open_inputs(o);
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(error_of(dir / "nothing.png").find("file not found"), std::string::npos);
  std::ofstream(dir / "notes.txt") << "hello";
  EXPECT_NE(error_of(dir / "notes.txt").find("unsupported"), std::string::npos);
  EXPECT_NE(error_of(dir / "notes.txt", InputKind::Image).find("unsupported image format"), std::string::npos);
  fs::create_directories(dir / "empty");
  EXPECT_NE(error_of(dir / "empty").find("no images"), std::string::npos);
  std::ofstream(dir / "garbage.mp4") << "this is not a video at all";
  EXPECT_NE(error_of(dir / "garbage.mp4").find("garbage.mp4"), std::string::npos);
}

}  // namespace
}  // namespace epc::infer
