// Calibration files of the real samples, and malformed lines naming file and line.
#include <gtest/gtest.h>

#include <random>

#include "data/calibration.hpp"
#include "tests/data/data_test_util.hpp"

namespace epc::data::test {
namespace {

fs::path raw_calib() { return raw_root() / "2011_09_26" / "calib_cam_to_cam.txt"; }

TEST(Calibration, CamToCamFocalLengthAndBaseline) {
  const CamToCamCalib c = read_calib_cam_to_cam(raw_calib());
  // All keys: corner_dist and, for each of 4 cameras, S K D R T S_rect R_rect P_rect.
  EXPECT_EQ(c.raw.numbers.size(), 33u);
  EXPECT_EQ(c.raw.text.at("calib_time"), "09-Jan-2012 13:57:47");
  EXPECT_EQ(c.raw.get("K_00", 9).at(0), 9.842439e+02);
  EXPECT_EQ(c.raw.get("D_02", 5).at(4), -6.770705e-02);
  for (int cam : {0, 1, 2, 3}) {
    const Intrinsics k = c.intrinsics(cam);
    EXPECT_DOUBLE_EQ(k.fx, 721.5377);
    EXPECT_DOUBLE_EQ(k.fy, 721.5377);
    EXPECT_DOUBLE_EQ(k.cx, 609.5593);
    EXPECT_DOUBLE_EQ(k.cy, 172.854);
    EXPECT_EQ(c.S_rect(cam), (std::array<int, 2>{1242, 375}));
  }
  Eigen::Matrix3d K;
  K << 721.5377, 0, 609.5593, 0, 721.5377, 172.854, 0, 0, 1;
  EXPECT_EQ(c.K(2), K);
  EXPECT_NEAR(c.camera_centre_x(2), 4.485728e+01 / -721.5377, 1e-15);
  EXPECT_NEAR(c.camera_centre_x(3), -3.395242e+02 / -721.5377, 1e-15);
  EXPECT_NEAR(c.camera_centre_x(0), 0.0, 1e-15);
  // b3 - b2 = 0.4705 + 0.0622 = 0.5327 m (KITTI's nominal 0.54 m).
  EXPECT_NEAR(c.stereo_baseline(), 0.5327, 0.0005);
  EXPECT_GT(c.stereo_baseline(), 0.52);
  EXPECT_LT(c.stereo_baseline(), 0.55);
  EXPECT_EQ(c.R_rect(0)(0, 0), 9.999239e-01);
  // The KITTI 2015 sample's calibration of the same day.
  const CamToCamCalib c15 = read_calib_cam_to_cam(shared_data() / "kitti2015_tiny" / "calib_cam_to_cam_2011_09_26.txt");
  EXPECT_DOUBLE_EQ(c15.intrinsics(2).fx, 721.5377);
  EXPECT_NEAR(c15.stereo_baseline(), c.stereo_baseline(), 1e-12);
}

TEST(Calibration, VeloAndImuToCam) {
  const RigidCalib v = read_calib_rigid(raw_root() / "2011_09_26" / "calib_velo_to_cam.txt");
  EXPECT_EQ(v.raw.text.at("calib_time"), "15-Mar-2012 11:37:16");
  EXPECT_EQ(v.R(0, 1), -9.999714e-01);
  EXPECT_EQ(v.T, Eigen::Vector3d(-4.069766e-03, -7.631618e-02, -2.717806e-01));
  const Matrix34d m = v.matrix();
  EXPECT_EQ(m(0, 3), v.T(0));
  EXPECT_EQ(m(1, 0), v.R(1, 0));
  EXPECT_EQ(v.raw.get("delta_f", 2).size(), 2u);
  // R is a rotation.
  EXPECT_LT((v.R * v.R.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-5);
  const RigidCalib imu = read_calib_rigid(raw_root() / "2011_09_26" / "calib_imu_to_velo.txt");
  EXPECT_EQ(imu.T(0), -8.086759e-01);
}

TEST(Calibration, ObjectBenchmarkFormatMatchesTheRawFiles) {
  const ObjectCalib o = read_object_calib(velodyne_sample() / "calib" / "000001.txt");
  const CamToCamCalib c = read_calib_cam_to_cam(raw_calib());
  const RigidCalib v = read_calib_rigid(raw_root() / "2011_09_26" / "calib_velo_to_cam.txt");
  const RigidCalib imu = read_calib_rigid(raw_root() / "2011_09_26" / "calib_imu_to_velo.txt");
  for (int k = 0; k < 4; ++k) EXPECT_EQ(o.P[size_t(k)], c.P_rect(k)) << "P" << k;
  EXPECT_EQ(o.R0_rect, c.R_rect(0));
  EXPECT_EQ(o.Tr_velo_to_cam, v.matrix());
  ASSERT_TRUE(o.Tr_imu_to_velo.has_value());
  EXPECT_EQ(*o.Tr_imu_to_velo, imu.matrix());
  EXPECT_DOUBLE_EQ(o.intrinsics(2).fx, 721.5377);
  EXPECT_NEAR(o.stereo_baseline(), 0.5327, 0.0005);
  // P2 * R0_rect * Tr_velo_to_cam, two ways.
  EXPECT_EQ(velo_to_image(o, 2), velo_to_image(c, v, 2));
}

TEST(Calibration, VeloToImageProducts) {
  ObjectCalib o;
  o.P[2] << 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12;
  o.R0_rect << 0, 1, 0, 1, 0, 0, 0, 0, 1;
  o.Tr_velo_to_cam << 0, 1, 0, 1, 1, 0, 0, 2, 0, 0, 1, 3;
  // P2 * [R0_rect 0; 0 1] * [Tr; 0 0 0 1], by hand.
  Matrix34d expected;
  expected << 1, 2, 3, 17, 5, 6, 7, 45, 9, 10, 11, 73;
  EXPECT_EQ(velo_to_image(o, 2), expected);
  // Bit for bit the sums the ground-truth maps were made with: k in order, the translation
  // column starting from P's (Eigen's own 3x3 product sums the third row otherwise).
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  for (int trial = 0; trial < 200; ++trial) {
    o.P[2] = Matrix34d::NullaryExpr([&] { return u(rng); });
    o.R0_rect = Eigen::Matrix3d::NullaryExpr([&] { return u(rng); });
    o.Tr_velo_to_cam = Matrix34d::NullaryExpr([&] { return u(rng); });
    const Matrix34d& P = o.P[2];
    const Eigen::Matrix3d& R = o.R0_rect;
    const Matrix34d& T = o.Tr_velo_to_cam;
    Matrix34d pr = P, sums;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) pr(i, j) = P(i, 0) * R(0, j) + P(i, 1) * R(1, j) + P(i, 2) * R(2, j);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 4; ++j)
        sums(i, j) = (j == 3 ? pr(i, 3) : 0.0) + pr(i, 0) * T(0, j) + pr(i, 1) * T(1, j) + pr(i, 2) * T(2, j);
    ASSERT_EQ(velo_to_image(o, 2), sums) << "trial " << trial;
  }
}

TEST(Calibration, MalformedLinesNameFileAndLine) {
  ScratchDir tmp;
  const fs::path f = tmp / "calib.txt";
  write_text(f, "calib_time: 09-Jan-2012 13:57:47\nK_00: 1 2 3\nP_rect_02: 7.2e+02 abc 3\n");
  expect_error([&] { read_calib_file(f); }, {f.string() + ":3", "P_rect_02", "'abc'"});
  write_text(f, "K_00: 1 2 3\nthis line has no colon\n");
  expect_error([&] { read_calib_file(f); }, {f.string() + ":2", "malformed line"});
  write_text(f, "K_00: 1 2 3\n\nK_00: 4 5 6\n");
  expect_error([&] { read_calib_file(f); }, {f.string() + ":3", "repeated", "line 1"});
  write_text(f, "K_00: 1 2 nan\n");
  expect_error([&] { read_calib_file(f); }, {f.string() + ":1", "'nan'"});
  write_text(f, "bad key: 1\n");
  expect_error([&] { read_calib_file(f); }, {f.string() + ":1", "malformed key"});
  write_text(f, "\n\n");
  expect_error([&] { read_calib_file(f); }, {f.string(), "empty"});
  expect_error([&] { read_calib_file(tmp / "none.txt"); }, {(tmp / "none.txt").string(), "not found"});

  // A key with the wrong number of values names the file, its line and the key.
  std::string text = calib_with_size(1242, 375);
  const size_t p = text.find("P_rect_02:");
  const size_t e = text.find('\n', p);
  text.replace(p, e - p, "P_rect_02: 1 0 2 0 0 1 2 0 0 0 1");  // 11 numbers
  write_text(f, text);
  expect_error([&] { read_calib_cam_to_cam(f); }, {f.string() + ":", "P_rect_02", "11 numbers, expected 12"});
  write_text(f, "R: 1 0 0 0 1 0 0 0 1\n");
  expect_error([&] { read_calib_rigid(f); }, {f.string(), "'T' not found"});
  write_text(f, "P0: 1 0 0 0 0 1 0 0 0 0 1 0\n");
  expect_error([&] { read_object_calib(f); }, {f.string(), "'P1' not found"});
}

}  // namespace
}  // namespace epc::data::test
