#pragma once
// KITTI calibration files: the raw recordings' calib_cam_to_cam.txt, calib_velo_to_cam.txt and
// calib_imu_to_velo.txt, and the object-benchmark calib/NNNNNN.txt (P0..P3, R0_rect,
// Tr_velo_to_cam, Tr_imu_to_velo). All are "key: numbers" lines; every reader throws
// epc::Error naming the file and the line on anything malformed, and the file and the key
// when a key is missing or has the wrong number of values.
#include <Eigen/Core>
#include <array>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace epc::data {

// A 3x4 projection K [R | t], or a rigid [R | T] as the files hold it (row-major in the files).
using Matrix34d = Eigen::Matrix<double, 3, 4>;

// Pinhole intrinsics in pixels, KITTI/OpenCV convention: pixel (x, y) has its centre at
// (x, y), so the first pixel's centre is (0, 0) (see docs/data.md).
struct Intrinsics {
  double fx = 0, fy = 0, cx = 0, cy = 0;
};

// A parsed "key: v0 v1 ..." file. Text-valued keys (calib_time) are kept verbatim in `text`;
// every other key must hold only numbers.
struct CalibFile {
  std::filesystem::path file;
  std::map<std::string, std::vector<double>> numbers;
  std::map<std::string, std::string> text;
  std::map<std::string, int> line_of;  // key -> 1-based line, for messages

  bool has(const std::string& key) const { return numbers.count(key) != 0; }
  // The values of key; Error naming the file and key if it is missing or (count > 0) does
  // not hold exactly `count` numbers.
  const std::vector<double>& get(const std::string& key, size_t count = 0) const;
  Eigen::Matrix3d mat3(const std::string& key) const;
  Matrix34d mat34(const std::string& key) const;
  Eigen::Vector3d vec3(const std::string& key) const;
};
CalibFile read_calib_file(const std::filesystem::path& file);

// calib_cam_to_cam.txt of a KITTI raw recording day (also KITTI 2015's calib_cam_to_cam/).
struct CamToCamCalib {
  CalibFile raw;  // all keys
  Matrix34d P_rect(int cam) const;       // P_rect_0<cam>
  Eigen::Matrix3d R_rect(int cam) const;  // R_rect_0<cam>
  std::array<int, 2> S_rect(int cam) const;  // rectified image size (width, height)
  Eigen::Matrix3d K(int cam) const;       // rectified intrinsics: the left 3x3 of P_rect_0<cam>
  Intrinsics intrinsics(int cam) const;
  // b_k = P_rect_0k[0,3] / -fx: the x position (metres) of camera k's centre in the rectified
  // frame of camera 0 (P_rect_0k = K [I | (-b_k, 0, 0)]); about -0.06 for camera 2, 0.47 for 3.
  double camera_centre_x(int cam) const;
  double stereo_baseline() const;  // b3 - b2 (about 0.54 m): distance between cameras 2 and 3
};
CamToCamCalib read_calib_cam_to_cam(const std::filesystem::path& file);

// calib_velo_to_cam.txt / calib_imu_to_velo.txt: R (3x3) and T (3), x_to = R x_from + T.
struct RigidCalib {
  CalibFile raw;
  Eigen::Matrix3d R = Eigen::Matrix3d::Zero();
  Eigen::Vector3d T = Eigen::Vector3d::Zero();
  Matrix34d matrix() const { return (Matrix34d() << R, T).finished(); }  // [R | T]
};
RigidCalib read_calib_rigid(const std::filesystem::path& file);

// Object-benchmark calibration (calib/NNNNNN.txt).
struct ObjectCalib {
  CalibFile raw;
  // P0..P3
  std::array<Matrix34d, 4> P{Matrix34d::Zero(), Matrix34d::Zero(), Matrix34d::Zero(), Matrix34d::Zero()};
  Eigen::Matrix3d R0_rect = Eigen::Matrix3d::Zero();
  Matrix34d Tr_velo_to_cam = Matrix34d::Zero();
  std::optional<Matrix34d> Tr_imu_to_velo;  // absent in some releases
  Intrinsics intrinsics(int cam) const;
  double stereo_baseline() const;  // from P2 and P3, as for CamToCamCalib
};
ObjectCalib read_object_calib(const std::filesystem::path& file);

// velodyne point -> image of camera `cam` (homogeneous 3x4): P_rect * R_rect_00 * [R|T]_velo_to_cam.
Matrix34d velo_to_image(const CamToCamCalib& cam_to_cam, const RigidCalib& velo_to_cam, int cam = 2);
Matrix34d velo_to_image(const ObjectCalib& calib, int cam = 2);  // P<cam> * R0_rect * Tr_velo_to_cam

}  // namespace epc::data
