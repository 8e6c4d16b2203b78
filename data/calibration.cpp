#include "data/calibration.hpp"

#include <cmath>
#include <set>

#include "data/text_parse.hpp"
#include "engine/error.hpp"

namespace epc::data {
namespace {

const std::set<std::string>& text_keys() {
  static const std::set<std::string> keys = {"calib_time"};
  return keys;
}

// "P" + "2" without GCC 12's false -Wrestrict on operator+(const char*, std::string&&).
std::string indexed(const char* prefix, long long k) {
  std::string s(prefix);
  s += std::to_string(k);
  return s;
}

std::string cam_key(const char* prefix, int cam) {
  if (cam < 0 || cam > 3) throw Error(std::string("KITTI camera index ") + std::to_string(cam) + " not in 0..3");
  return std::string(prefix) + "0" + std::to_string(cam);
}

// First of `keys` present in the file (aliases used by the object / tracking benchmarks).
const std::string* first_present(const CalibFile& c, std::initializer_list<const char*> keys,
                                 std::string& storage) {
  for (const char* k : keys) {
    if (c.has(k)) {
      storage = k;
      return &storage;
    }
  }
  return nullptr;
}

double baseline_from(const Matrix34d& p2, const Matrix34d& p3, const std::filesystem::path& file) {
  if (p2(0, 0) == 0.0 || p3(0, 0) == 0.0) throw Error(file.string() + ": zero focal length in P2/P3");
  const double b2 = p2(0, 3) / -p2(0, 0);
  const double b3 = p3(0, 3) / -p3(0, 0);
  return b3 - b2;
}

Intrinsics intrinsics_from(const Matrix34d& p, const std::filesystem::path& file, const std::string& key) {
  Intrinsics k{p(0, 0), p(1, 1), p(0, 2), p(1, 2)};
  if (!(k.fx > 0) || !(k.fy > 0)) throw Error(file.string() + ": " + key + " has a non-positive focal length");
  return k;
}

// a * [b; 0 0 0 1] for 3x4 a and b, accumulated over k in order from a's translation column:
// the sums the ground-truth maps were always made with. (Eigen's own product sums the third
// row of a 3-row result in another order, which can move a depth by one ulp.)
Matrix34d compose(const Matrix34d& a, const Matrix34d& b) {
  Matrix34d c = Matrix34d::Zero();
  c.col(3) = a.col(3);
  for (int k = 0; k < 3; ++k) c += a.col(k) * b.row(k);
  return c;
}

}  // namespace

const std::vector<double>& CalibFile::get(const std::string& key, size_t count) const {
  const auto it = numbers.find(key);
  if (it == numbers.end()) {
    if (text.count(key)) throw Error(file.string() + ": key '" + key + "' holds text, not numbers");
    throw Error(file.string() + ": key '" + key + "' not found");
  }
  if (count && it->second.size() != count) {
    const auto l = line_of.find(key);
    throw Error(file.string() + ":" + std::to_string(l == line_of.end() ? 0 : l->second) + ": key '" + key +
                "' has " + std::to_string(it->second.size()) + " numbers, expected " + std::to_string(count));
  }
  return it->second;
}

Eigen::Matrix3d CalibFile::mat3(const std::string& key) const {
  return Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(get(key, 9).data());
}

Matrix34d CalibFile::mat34(const std::string& key) const {
  return Eigen::Map<const Eigen::Matrix<double, 3, 4, Eigen::RowMajor>>(get(key, 12).data());
}

Eigen::Vector3d CalibFile::vec3(const std::string& key) const {
  return Eigen::Map<const Eigen::Vector3d>(get(key, 3).data());
}

CalibFile read_calib_file(const std::filesystem::path& file) {
  const std::vector<std::string> lines = text::read_lines(file);
  CalibFile c;
  c.file = file;
  for (size_t i = 0; i < lines.size(); ++i) {
    const std::string_view line = text::trim(lines[i]);
    if (line.empty()) continue;
    const size_t colon = line.find(':');
    if (colon == std::string_view::npos)
      throw Error(text::where(file, i) + ": malformed line (no 'key:'): '" + printable(line) + "'");
    const std::string key(text::trim(line.substr(0, colon)));
    if (key.empty() || text::split_ws(key).size() != 1)
      throw Error(text::where(file, i) + ": malformed key '" + printable(key) + "'");
    if (c.line_of.count(key))
      throw Error(text::where(file, i) + ": key '" + printable(key) + "' repeated (first on line " +
                  std::to_string(c.line_of[key]) + ")");
    c.line_of[key] = int(i + 1);
    const std::string_view rest = text::trim(line.substr(colon + 1));
    if (text_keys().count(key)) {
      c.text[key] = std::string(rest);
      continue;
    }
    std::vector<double> values;
    for (const std::string_view tok : text::split_ws(rest)) {
      double v = 0;
      if (!text::parse_double(tok, v))
        throw Error(text::where(file, i) + ": key '" + printable(key) + "': '" + printable(tok) + "' is not a number");
      values.push_back(v);
    }
    c.numbers[key] = std::move(values);
  }
  if (c.numbers.empty() && c.text.empty()) throw Error(file.string() + ": empty calibration file");
  return c;
}

// ---- calib_cam_to_cam.txt ----

Matrix34d CamToCamCalib::P_rect(int cam) const { return raw.mat34(cam_key("P_rect_", cam)); }
Eigen::Matrix3d CamToCamCalib::R_rect(int cam) const { return raw.mat3(cam_key("R_rect_", cam)); }

std::array<int, 2> CamToCamCalib::S_rect(int cam) const {
  const std::string key = cam_key("S_rect_", cam);
  const auto& v = raw.get(key, 2);
  const double w = std::nearbyint(v[0]), h = std::nearbyint(v[1]);
  if (w <= 0 || h <= 0 || std::abs(w - v[0]) > 1e-6 || std::abs(h - v[1]) > 1e-6)
    throw Error(raw.file.string() + ": " + key + " is not a positive integer size");
  // Depth maps are allocated at this size (velodyne_depth_map): the image readers' limit.
  constexpr double kMaxSide = 32768;
  const auto side = [](double x) { return x < 1e15 ? std::to_string((long long)x) : text::format_double(x); };
  if (w > kMaxSide || h > kMaxSide)
    throw Error(raw.file.string() + ": " + key + " is " + side(w) + "x" + side(h) + ", beyond the limit of 32768 pixels a side");
  return {int(w), int(h)};
}

Eigen::Matrix3d CamToCamCalib::K(int cam) const { return P_rect(cam).leftCols<3>(); }

Intrinsics CamToCamCalib::intrinsics(int cam) const {
  return intrinsics_from(P_rect(cam), raw.file, cam_key("P_rect_", cam));
}

double CamToCamCalib::camera_centre_x(int cam) const {
  const Matrix34d p = P_rect(cam);
  if (p(0, 0) == 0.0) throw Error(raw.file.string() + ": zero focal length in " + cam_key("P_rect_", cam));
  return p(0, 3) / -p(0, 0);
}

double CamToCamCalib::stereo_baseline() const { return baseline_from(P_rect(2), P_rect(3), raw.file); }

CamToCamCalib read_calib_cam_to_cam(const std::filesystem::path& file) {
  CamToCamCalib c;
  c.raw = read_calib_file(file);
  // Validate what every user needs now, so a broken file fails at load and not mid-training.
  for (int cam : {2, 3}) {
    (void)c.P_rect(cam);
    (void)c.intrinsics(cam);
  }
  (void)c.R_rect(0);
  return c;
}

// ---- calib_velo_to_cam.txt / calib_imu_to_velo.txt ----

RigidCalib read_calib_rigid(const std::filesystem::path& file) {
  RigidCalib c;
  c.raw = read_calib_file(file);
  c.R = c.raw.mat3("R");
  c.T = c.raw.vec3("T");
  return c;
}

// ---- object benchmark calib ----

Intrinsics ObjectCalib::intrinsics(int cam) const {
  if (cam < 0 || cam > 3) throw Error("KITTI camera index " + std::to_string(cam) + " not in 0..3");
  return intrinsics_from(P[size_t(cam)], raw.file, indexed("P", cam));
}

double ObjectCalib::stereo_baseline() const { return baseline_from(P[2], P[3], raw.file); }

ObjectCalib read_object_calib(const std::filesystem::path& file) {
  ObjectCalib c;
  c.raw = read_calib_file(file);
  for (size_t k = 0; k < 4; ++k) c.P[k] = c.raw.mat34(indexed("P", static_cast<long long>(k)));
  std::string key;
  if (!first_present(c.raw, {"R0_rect", "R_rect"}, key)) throw Error(file.string() + ": key 'R0_rect' not found");
  c.R0_rect = c.raw.mat3(key);
  if (!first_present(c.raw, {"Tr_velo_to_cam", "Tr_velo_cam"}, key))
    throw Error(file.string() + ": key 'Tr_velo_to_cam' not found");
  c.Tr_velo_to_cam = c.raw.mat34(key);
  if (first_present(c.raw, {"Tr_imu_to_velo", "Tr_imu_velo"}, key)) c.Tr_imu_to_velo = c.raw.mat34(key);
  return c;
}

Matrix34d velo_to_image(const CamToCamCalib& cam_to_cam, const RigidCalib& velo_to_cam, int cam) {
  const Matrix34d r_rect = (Matrix34d() << cam_to_cam.R_rect(0), Eigen::Vector3d::Zero()).finished();
  return compose(compose(cam_to_cam.P_rect(cam), r_rect), velo_to_cam.matrix());
}

Matrix34d velo_to_image(const ObjectCalib& calib, int cam) {
  if (cam < 0 || cam > 3) throw Error("KITTI camera index " + std::to_string(cam) + " not in 0..3");
  const Matrix34d r_rect = (Matrix34d() << calib.R0_rect, Eigen::Vector3d::Zero()).finished();
  return compose(compose(calib.P[size_t(cam)], r_rect), calib.Tr_velo_to_cam);
}

}  // namespace epc::data
