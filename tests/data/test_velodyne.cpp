// Velodyne scan -> sparse depth map in camera 2 on the shared sample scan.
#include <gtest/gtest.h>

#include <cmath>

#include "data/velodyne.hpp"
#include "tests/data/data_test_util.hpp"

namespace epc::data::test {
namespace {

fs::path scan_file() { return velodyne_sample() / "velodyne" / "0000000001.bin"; }

TEST(Velodyne, ReadsTheSampleScan) {
  const auto pts = read_velodyne_bin(scan_file());
  EXPECT_EQ(pts.size(), 116631u);  // README
  size_t far = 0;
  for (const auto& p : pts) far += std::sqrt(p.x * p.x + p.y * p.y) > 120.0f;
  EXPECT_EQ(far, 0u);  // a Velodyne HDL-64E sees up to about 120 m
}

TEST(Velodyne, ProjectionIsAPlausibleSparseDepthMap) {
  const auto pts = read_velodyne_bin(scan_file());
  const ObjectCalib calib = read_object_calib(velodyne_sample() / "calib" / "000001.txt");
  const ImageRGB image = read_png_rgb(velodyne_sample() / "image_2" / "0000000001.png");
  ProjectionStats st;
  const ScalarMap d = velodyne_depth_map(pts, calib, image.width, image.height, 2, {}, &st);
  ASSERT_EQ(d.width, 1242);
  ASSERT_EQ(d.height, 375);
  size_t valid = 0;
  float lo = 1e9f, hi = 0;
  double near_rows = 0, far_rows = 0;
  size_t n_near = 0, n_far = 0;
  for (int y = 0; y < d.height; ++y)
    for (int x = 0; x < d.width; ++x) {
      const float v = d.values[size_t(y) * size_t(d.width) + size_t(x)];
      if (v <= 0) continue;
      ++valid;
      lo = std::min(lo, v);
      hi = std::max(hi, v);
      if (y > 320) near_rows += v, ++n_near;                // road just ahead
      if (y > 150 && y < 200) far_rows += v, ++n_far;       // around the horizon
    }
  const double frac = double(valid) / double(d.values.size());
  EXPECT_GT(frac, 0.02);  // a few percent (measured 4.1 %)
  EXPECT_LT(frac, 0.08);
  EXPECT_GE(lo, 1.0f);
  EXPECT_LE(hi, 80.0f);
  EXPECT_EQ(st.points, pts.size());
  EXPECT_GT(st.in_front, pts.size() / 3);  // roughly the front half
  EXPECT_LT(st.in_front, pts.size() * 2 / 3);
  EXPECT_EQ(st.pixels, valid);
  EXPECT_LE(st.pixels, st.in_image);
  ASSERT_GT(n_near, 100u);
  ASSERT_GT(n_far, 100u);
  EXPECT_LT(near_rows / double(n_near) * 3.0, far_rows / double(n_far));  // the ground recedes upwards

  // The raw-calibration path (calib_cam_to_cam + calib_velo_to_cam of the same day) agrees.
  const CamToCamCalib c2c = read_calib_cam_to_cam(raw_root() / "2011_09_26" / "calib_cam_to_cam.txt");
  const RigidCalib v2c = read_calib_rigid(raw_root() / "2011_09_26" / "calib_velo_to_cam.txt");
  EXPECT_EQ(velodyne_depth_map(pts, c2c, v2c, 2).values, d.values);
}

TEST(Velodyne, ConsistentWithP2R0RectTrVeloToCam) {
  // Recompute independently with 4x4 matrices from the calib file's raw numbers: every valid
  // pixel holds the smallest depth of the points that land on it, and every point in front
  // that lands in the image is accounted for.
  const auto pts = read_velodyne_bin(scan_file());
  const ObjectCalib calib = read_object_calib(velodyne_sample() / "calib" / "000001.txt");
  const auto& P = calib.raw.get("P2", 12);
  const auto& R = calib.raw.get("R0_rect", 9);
  const auto& T = calib.raw.get("Tr_velo_to_cam", 12);
  Eigen::Matrix4d P4 = Eigen::Matrix4d::Identity(), R4 = P4, T4 = P4;
  P4.topRows<3>() = Eigen::Map<const Eigen::Matrix<double, 3, 4, Eigen::RowMajor>>(P.data());
  R4.topLeftCorner<3, 3>() = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(R.data());
  T4.topRows<3>() = Eigen::Map<const Eigen::Matrix<double, 3, 4, Eigen::RowMajor>>(T.data());
  const Eigen::Matrix4d M = P4 * R4 * T4;
  const int W = 1242, H = 375;
  std::vector<double> best(size_t(W) * H, 0.0);
  for (const auto& p : pts) {
    if (p.x < 0) continue;
    const Eigen::Vector4d q = M * Eigen::Vector4d(p.x, p.y, p.z, 1.0);
    if (q[2] <= 0) continue;
    const long u = std::lround(q[0] / q[2]) - 1, v = std::lround(q[1] / q[2]) - 1;  // monodepth's -1
    if (u < 0 || v < 0 || u >= W || v >= H) continue;
    double& b = best[size_t(v) * W + size_t(u)];
    if (b == 0 || q[2] < b) b = q[2];
  }
  const ScalarMap d = velodyne_depth_map(pts, calib, W, H);
  size_t mismatched = 0, valid = 0;
  for (size_t i = 0; i < best.size(); ++i) {
    valid += best[i] > 0;
    const bool same = (best[i] == 0) == (d.values[i] == 0) && std::abs(best[i] - double(d.values[i])) < 1e-4;
    mismatched += !same;
  }
  // lround (half away from zero) and the library's half-to-even differ only on exact halves.
  EXPECT_LE(mismatched, valid / 1000 + 1);
  EXPECT_GT(valid, 10000u);
}

TEST(Velodyne, MatlabOffsetShiftsByOnePixel) {
  const auto pts = read_velodyne_bin(scan_file());
  const ObjectCalib calib = read_object_calib(velodyne_sample() / "calib" / "000001.txt");
  const ScalarMap a = velodyne_depth_map(pts, calib, 1242, 375);
  VelodyneProjection centred;
  centred.matlab_offset = false;
  const ScalarMap b = velodyne_depth_map(pts, calib, 1242, 375, 2, centred);
  size_t differ = 0;
  for (int y = 0; y + 1 < 375; ++y)
    for (int x = 0; x + 1 < 1242; ++x)
      differ += a.values[size_t(y) * 1242 + size_t(x)] != b.values[size_t(y + 1) * 1242 + size_t(x + 1)];
  EXPECT_EQ(differ, 0u);
  VelodyneProjection vel;
  vel.velodyne_depth = true;  // depth = velodyne x: the camera is about 0.27 m ahead of the velodyne
  const ScalarMap c = velodyne_depth_map(pts, calib, 1242, 375, 2, vel);
  double diff = 0;
  size_t n = 0;
  for (size_t i = 0; i < a.values.size(); ++i)
    if (a.values[i] > 0 && c.values[i] > 0) diff += double(a.values[i] - c.values[i]), ++n;
  EXPECT_NEAR(diff / double(n), -0.27, 0.1);
}

TEST(Velodyne, BadScansNameTheFile) {
  ScratchDir tmp;
  std::vector<uint8_t> bytes = read_bytes(scan_file());
  bytes.resize(bytes.size() - 7);
  write_bytes(tmp / "cut.bin", bytes);
  expect_error([&] { read_velodyne_bin(tmp / "cut.bin"); }, {(tmp / "cut.bin").string(), "truncated"});
  expect_error([&] { read_velodyne_bin(tmp / "none.bin"); }, {(tmp / "none.bin").string(), "not found"});
  std::vector<VelodynePoint> pts = {{1, 2, 3, 0.5f}, {4, 5, 6, 0.25f}};
  write_velodyne_bin(tmp / "two.bin", pts);
  const auto back = read_velodyne_bin(tmp / "two.bin");
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[1].z, 6.0f);
  expect_error([&] { project_velodyne(pts, Matrix34d::Zero(), 0, 10); }, {"project_velodyne", "0x10"});
}

}  // namespace
}  // namespace epc::data::test
