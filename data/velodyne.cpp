#include "data/velodyne.hpp"

#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>

#include "engine/error.hpp"

namespace epc::data {

static_assert(sizeof(VelodynePoint) == 16, "VelodynePoint must be 4 packed floats");

std::vector<VelodynePoint> read_velodyne_bin(const std::filesystem::path& file) {
  static_assert(std::endian::native == std::endian::little, "velodyne .bin files are little endian");
  std::error_code ec;
  if (!std::filesystem::exists(file, ec)) throw Error(file.string() + ": file not found");
  const auto size = std::filesystem::file_size(file, ec);
  if (ec) throw Error(file.string() + ": cannot read the file size: " + ec.message());
  if (size % 16 != 0)
    throw Error(file.string() + ": " + std::to_string(size) +
                " bytes is not a whole number of velodyne points (16 bytes each: truncated?)");
  std::ifstream in(file, std::ios::binary);
  if (!in) throw Error(file.string() + ": cannot open for reading");
  std::vector<VelodynePoint> pts(size / 16);
  if (size && !in.read(reinterpret_cast<char*>(pts.data()), std::streamsize(size)))
    throw Error(file.string() + ": read error");
  for (size_t i = 0; i < pts.size(); ++i) {
    const auto& p = pts[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z) || !std::isfinite(p.reflectance))
      throw Error(file.string() + ": point " + std::to_string(i) + " is not finite (not a velodyne scan?)");
  }
  return pts;
}

void write_velodyne_bin(const std::filesystem::path& file, const std::vector<VelodynePoint>& points) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  if (!out) throw Error(file.string() + ": cannot open for writing");
  out.write(reinterpret_cast<const char*>(points.data()), std::streamsize(points.size() * sizeof(VelodynePoint)));
  out.close();
  if (!out) throw Error(file.string() + ": write error (disk full?)");
}

ScalarMap project_velodyne(const std::vector<VelodynePoint>& points, const Matrix34d& P, int width, int height,
                           const VelodyneProjection& options, ProjectionStats* stats) {
  if (width <= 0 || height <= 0)
    throw Error("project_velodyne: image size " + std::to_string(width) + "x" + std::to_string(height));
  ScalarMap m;
  m.width = width;
  m.height = height;
  m.values.assign(size_t(width) * size_t(height), 0.0f);
  ProjectionStats s;
  s.points = points.size();
  const double off = options.matlab_offset ? 1.0 : 0.0;
  for (const VelodynePoint& p : points) {
    if (!(p.x >= 0.0f)) continue;  // behind the velodyne (monodepth: velo[:, 0] >= 0)
    const double x = p.x, y = p.y, z = p.z;
    const Eigen::Vector3d q = P.col(0) * x + P.col(1) * y + P.col(2) * z + P.col(3);  // u, v, w; summed in this order
    const double u = q.x(), v = q.y(), w = q.z();
    if (!(w > 0.0)) continue;  // not in front of the camera
    ++s.in_front;
    // np.round: half to even, which nearbyint gives in the default rounding mode.
    const double px = std::nearbyint(u / w) - off;
    const double py = std::nearbyint(v / w) - off;
    if (!(px >= 0.0 && py >= 0.0 && px < double(width) && py < double(height))) continue;
    ++s.in_image;
    const double depth = options.velodyne_depth ? x : w;
    if (!(depth > 0.0)) continue;
    float& dst = m.values[size_t(py) * size_t(width) + size_t(px)];
    const float d = float(depth);
    if (dst == 0.0f) {
      dst = d;
      ++s.pixels;
    } else if (d < dst) {
      dst = d;  // nearest depth wins
    }
  }
  if (stats) *stats = s;
  return m;
}

ScalarMap velodyne_depth_map(const std::vector<VelodynePoint>& points, const CamToCamCalib& cam_to_cam,
                             const RigidCalib& velo_to_cam, int cam, const VelodyneProjection& options,
                             ProjectionStats* stats) {
  const auto size = cam_to_cam.S_rect(cam);
  return project_velodyne(points, velo_to_image(cam_to_cam, velo_to_cam, cam), size[0], size[1], options, stats);
}

ScalarMap velodyne_depth_map(const std::vector<VelodynePoint>& points, const ObjectCalib& calib, int width,
                             int height, int cam, const VelodyneProjection& options, ProjectionStats* stats) {
  return project_velodyne(points, velo_to_image(calib, cam), width, height, options, stats);
}

}  // namespace epc::data
