#pragma once
// Velodyne scans (.bin: float32 x, y, z, reflectance per point, little endian) and their
// projection into a camera as a sparse depth map: the procedure that makes the Eigen-split
// ground truth (monodepth's kitti_utils.generate_depth_map).
#include <array>
#include <filesystem>
#include <vector>

#include "data/calibration.hpp"
#include "data/kitti_io.hpp"

namespace epc::data {

struct VelodynePoint {
  float x, y, z, reflectance;  // metres, velodyne frame (x forward, y left, z up)
};
// Error naming the file if it is missing or its size is not a multiple of 16 bytes.
std::vector<VelodynePoint> read_velodyne_bin(const std::filesystem::path& file);
void write_velodyne_bin(const std::filesystem::path& file, const std::vector<VelodynePoint>& points);

struct VelodyneProjection {
  // monodepth / the KITTI MATLAB code subtract 1 after rounding (a 1-based legacy); true keeps
  // that so the map equals the published Eigen ground truth pixel for pixel. false puts a
  // point at the pixel whose centre is nearest (round(u), round(v)).
  bool matlab_offset = true;
  // true: depth = the velodyne x (forward distance); false (default, as monodepth): the
  // projective depth, the third row of P_velo_to_image applied to the point.
  bool velodyne_depth = false;
};

struct ProjectionStats {
  size_t points = 0;         // in the scan
  size_t in_front = 0;       // velodyne x >= 0 and depth > 0
  size_t in_image = 0;       // of those, landing in the image
  size_t pixels = 0;         // distinct pixels written (nearest depth wins on collisions)
};

// Sparse depth map (metres, 0 = no point) of size width x height. P_velo_to_image is the
// 3x4 velodyne -> image matrix (see velo_to_image in calibration.hpp). Keeps points with
// velodyne x >= 0 and positive depth, rounds to the nearest pixel (ties to even, as NumPy),
// nearest depth wins per pixel.
ScalarMap project_velodyne(const std::vector<VelodynePoint>& points, const Matrix34d& P_velo_to_image, int width,
                           int height, const VelodyneProjection& options = {}, ProjectionStats* stats = nullptr);

// Raw recordings: the image size is the rectified size S_rect_0<cam> of calib_cam_to_cam.
ScalarMap velodyne_depth_map(const std::vector<VelodynePoint>& points, const CamToCamCalib& cam_to_cam,
                             const RigidCalib& velo_to_cam, int cam = 2, const VelodyneProjection& options = {},
                             ProjectionStats* stats = nullptr);
// Object benchmark: the calib file has no image size; give the image's.
ScalarMap velodyne_depth_map(const std::vector<VelodynePoint>& points, const ObjectCalib& calib, int width,
                             int height, int cam = 2, const VelodyneProjection& options = {},
                             ProjectionStats* stats = nullptr);

}  // namespace epc::data
