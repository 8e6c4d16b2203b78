// Output writers and host resampling: KITTI encodings, the disparity formula, PLY, poses.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "data/kitti_io.hpp"
#include "engine/error.hpp"
#include "infer/frame_outputs.hpp"
#include "data/maps.hpp"
#include "infer/trajectory.hpp"
#include "infer/writers.hpp"
#include "tests/infer/infer_test_util.hpp"

namespace epc::infer {
namespace {

using test::TempDir;

TEST(Resize, ConstantStaysConstantAndFlowScales) {
  data::Map flow(4, 2, 2);
  for (size_t i = 0; i < flow.plane(); ++i) {
    flow.data[i] = 1.5f;
    flow.data[flow.plane() + i] = -2.0f;
  }
  const data::Map big = data::resize_flow(flow, 12, 5);
  ASSERT_EQ(big.width, 12);
  ASSERT_EQ(big.height, 5);
  for (size_t i = 0; i < big.plane(); ++i) {
    EXPECT_FLOAT_EQ(big.data[i], 1.5f * 3.0f);
    EXPECT_FLOAT_EQ(big.data[big.plane() + i], -2.0f * 2.5f);
  }
}

TEST(Resize, BilinearPixelCentres) {
  data::Map m(2, 1, 1);
  m.data = {0.0f, 1.0f};
  const data::Map r = resize_bilinear(m, 4, 1);  // sources -0.25, 0.25, 0.75, 1.25 -> clamped
  EXPECT_FLOAT_EQ(r.data[0], 0.0f);
  EXPECT_FLOAT_EQ(r.data[1], 0.25f);
  EXPECT_FLOAT_EQ(r.data[2], 0.75f);
  EXPECT_FLOAT_EQ(r.data[3], 1.0f);
}

TEST(Resize, ValidOnlyIgnoresInvalidTaps) {
  data::Map m(2, 1, 1);
  m.data = {0.0f, 10.0f};  // left pixel invalid
  const data::Map r = data::resize_valid(m, 4, 1);
  EXPECT_FLOAT_EQ(r.data[0], 0.0f);   // only the invalid tap
  EXPECT_FLOAT_EQ(r.data[1], 0.0f);   // 75 % invalid weight
  EXPECT_FLOAT_EQ(r.data[2], 10.0f);  // 75 % valid: renormalised, not blended with 0
  EXPECT_FLOAT_EQ(r.data[3], 10.0f);
}

TEST(Writers, KittiScalarClampsAndInvalidates) {
  TempDir dir("writers_scalar");
  data::Map m(4, 1, 1);
  m.data = {12.5f, 1000.0f, -1.0f, std::nanf("")};
  write_kitti_scalar(dir / "d.png", m);
  const data::ScalarMap r = data::read_kitti_scalar_png(dir / "d.png");
  EXPECT_FLOAT_EQ(r.values[0], 12.5f);
  EXPECT_FLOAT_EQ(r.values[1], kMaxKittiValue);
  EXPECT_EQ(r.values[2], 0.0f);
  EXPECT_EQ(r.values[3], 0.0f);
}

// The disparity formula on a mock frame of constant depth: disp = fx * B / depth.
TEST(Writers, ConstantDepthGivesFxBaselineOverDepth) {
  TempDir dir("writers_disp");
  const int W = 200, H = 60;
  data::ImageRGB image = test::synthetic_frame(W, H, 0);
  data::Map depth(64, 64, 1);
  std::fill(depth.data.begin(), depth.data.end(), 8.0f);
  FrameData fd;
  fd.original = &image;
  fd.camera.k = {180.0, 170.0, 99.5, 29.5};
  fd.camera.baseline = 0.54;
  fd.depth = &depth;
  const auto outs = write_frame_outputs(dir.path(), "frame", fd, {});
  EXPECT_EQ(outs, (std::vector<std::string>{"depth/frame.png", "depth_color/frame.png", "disp/frame.png"}));
  const data::ScalarMap d = data::read_kitti_scalar_png(dir / "depth/frame.png");
  const data::ScalarMap disp = data::read_kitti_scalar_png(dir / "disp/frame.png");
  ASSERT_EQ(disp.width, W);
  ASSERT_EQ(disp.height, H);
  for (size_t i = 0; i < d.values.size(); ++i) {
    ASSERT_FLOAT_EQ(d.values[i], 8.0f);
    ASSERT_NEAR(disp.values[i], 180.0 * 0.54 / 8.0, 1.0 / 512);
  }
}

// A static scene's flow is the rigid flow of its depth and camera motion: residual 0. A pixel
// whose flow is moved by (3, -4) px has residual 5; no positive depth or a point moved behind
// the camera gives 0.
TEST(Writers, ResidualFlowIsWhatTheCameraMotionDoesNotExplain) {
  const int W = 12, H = 8;
  const data::Intrinsics k{20.0, 18.0, 5.5, 3.5};
  const Eigen::Isometry3d T = Eigen::Translation3d(0.1, -0.05, -0.6) * Eigen::AngleAxisd(0.02, Eigen::Vector3d::UnitY());
  data::Map depth(W, H, 1), flow(W, H, 2);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const size_t i = size_t(y) * W + size_t(x);
      const double d = 4.0 + 0.25 * x + 0.1 * y;
      depth.data[i] = float(d);
      const Eigen::Vector3d X = T * Eigen::Vector3d(d * (x - k.cx) / k.fx, d * (y - k.cy) / k.fy, d);
      flow.data[i] = float(k.fx * X.x() / X.z() + k.cx - x);
      flow.data[flow.plane() + i] = float(k.fy * X.y() / X.z() + k.cy - y);
    }
  const size_t moved = 3 * W + 4, no_depth = 5 * W + 7, behind = 6 * W + 2;
  flow.data[moved] += 3.0f;
  flow.data[flow.plane() + moved] -= 4.0f;
  depth.data[no_depth] = 0.0f;
  depth.data[behind] = 0.3f;  // 0.3 m ahead, the camera moves 0.6 m forward
  const data::Map r = residual_flow(depth, flow, T, k);
  ASSERT_EQ(r.channels, 1);
  for (size_t i = 0; i < r.data.size(); ++i) {
    if (i == moved) EXPECT_NEAR(r.data[i], 5.0f, 1e-4f);
    else if (i == behind) EXPECT_EQ(r.data[i], 0.0f);
    else EXPECT_NEAR(r.data[i], 0.0f, 1e-4f) << "pixel " << i;
  }
  EXPECT_THROW(residual_flow(depth, depth, T, k), Error);
}

TEST(Writers, PlyHeaderAndVertexCount) {
  TempDir dir("writers_ply");
  data::Map depth(3, 2, 1);
  depth.data = {1, 2, 0, 4, -1, 6};  // two invalid
  data::ImageRGB colour = test::synthetic_frame(3, 2, 0);
  EXPECT_EQ(write_ply(dir / "c.ply", depth, colour, {2, 2, 1, 0.5}), 4u);
  std::ifstream in(dir / "c.ply", std::ios::binary);
  std::string line, header;
  int vertices = -1;
  while (std::getline(in, line)) {
    header += line + "\n";
    if (line.rfind("element vertex ", 0) == 0) vertices = std::stoi(line.substr(15));
    if (line == "end_header") break;
  }
  EXPECT_EQ(header.rfind("ply\nformat binary_little_endian 1.0\n", 0), 0u);
  EXPECT_EQ(vertices, 4);
  std::vector<char> body((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_EQ(body.size(), 4u * 15u);
  float xyz[3];
  std::memcpy(xyz, body.data() + 15, sizeof xyz);  // second vertex: pixel (1, 0), depth 2
  EXPECT_FLOAT_EQ(xyz[0], 0.0f);
  EXPECT_FLOAT_EQ(xyz[1], (0 - 0.5f) / 2 * 2);
  EXPECT_FLOAT_EQ(xyz[2], 2.0f);
}

TEST(Trajectory, ChainsInverseRelativeMotion) {
  // The camera moves 1 m forward per frame: X_t+1 = X_t - (0, 0, 1).
  const Eigen::Isometry3d forward(Eigen::Translation3d(0, 0, -1));
  Trajectory t;
  EXPECT_EQ(t.pose().matrix(), Eigen::Matrix4d::Identity());
  t.advance(forward);
  t.advance(forward);
  EXPECT_DOUBLE_EQ(t.pose().translation().z(), 2.0);  // camera 2 sits at z = 2 in the world (frame 0)
  // Advancing by a motion and then by its inverse comes back to the start.
  const Eigen::Isometry3d r = Eigen::Translation3d(0.5, -0.2, 0) * Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY());
  const Eigen::Isometry3d before = t.pose();
  t.advance(r);
  EXPECT_GT((t.pose().matrix() - before.matrix()).cwiseAbs().maxCoeff(), 0.1);
  t.advance(r.inverse());
  EXPECT_LT((t.pose().matrix() - before.matrix()).cwiseAbs().maxCoeff(), 1e-12);
}

}  // namespace
}  // namespace epc::infer
