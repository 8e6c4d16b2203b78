#pragma once
// Shared helpers of the epc-synth tests (tests/data/test_synth*.cpp): cached renders of a few
// scenes, and the independent geometry the tests check the ground truth against (computed
// from what the generator writes: depth, intrinsics, poses; never from its internals).
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <unistd.h>

#include "data/synth.hpp"

namespace epc::data::synth::test {

namespace fs = std::filesystem;

// A frame pair t, t+1 of one scene with everything the tests look at.
struct PairCase {
  std::string name;
  Scene scene;
  Intrinsics K;
  int frame = 0;
  View left0, left1, right0;
  MotionGT gt;
};

inline PairCase make_case(const std::string& name, const SceneOptions& so, uint64_t seed, int frame, int width = 416,
                          int height = 128) {
  PairCase c;
  c.name = name;
  c.scene = make_scene(so, seed);
  c.K = kitti_intrinsics(width, height);
  c.frame = frame;
  RenderOptions ro;
  ro.threads = 2;
  c.left0 = render_view(c.scene, c.K, frame, 2, ro);
  c.left1 = render_view(c.scene, c.K, frame + 1, 2, ro);
  c.right0 = render_view(c.scene, c.K, frame, 3, ro);
  c.gt = motion_ground_truth(c.scene, c.K, c.left0, frame, 2);
  return c;
}

// Four scenes, each rendered once per test process (ctest runs one test per process, so a
// test only pays for the cases it uses): 0 a drive frame in mid-sequence, 1 a KITTI 2015 style
// pair, 2 a pair with the Fig.-4 car, 3 a pair with cars crossing the street (--crossing).
inline const PairCase& get_case(int k) {
  static std::map<int, PairCase> cache;
  auto it = cache.find(k);
  if (it != cache.end()) return it->second;
  SceneOptions pair;
  pair.frames = 2;
  pair.moving_objects = 5;
  PairCase c;
  if (k == 0) {
    SceneOptions drive;
    drive.frames = 40;
    drive.moving_objects = 6;
    c = make_case("drive", drive, sequence_seed(11, 0), 17);
  } else if (k == 1) {
    c = make_case("pair", pair, pair_seed(11, 3), 0);
  } else if (k == 3) {
    SceneOptions crossing = pair;
    crossing.moving_objects = 3;
    crossing.crossing_objects = 2;
    c = make_case("cross", crossing, pair_seed(11, 3), 0);
  } else {
    SceneOptions fig4 = pair;
    fig4.static_ahead_prob = 1.0;
    fig4.moving_objects = 3;
    c = make_case("fig4", fig4, pair_seed(12, 0), 0);
  }
  return cache.emplace(k, std::move(c)).first->second;
}
inline std::vector<const PairCase*> cases() { return {&get_case(0), &get_case(1), &get_case(2), &get_case(3)}; }

// Camera 2 coordinates of pixel (x, y) at depth z (camera z).
inline Eigen::Vector3d backproject(const Intrinsics& K, double x, double y, double z) {
  return {(x - K.cx) / K.fx * z, (y - K.cy) / K.fy * z, z};
}
inline void project(const Intrinsics& K, const Eigen::Vector3d& p, double& u, double& v) {
  u = K.fx * p.x() / p.z() + K.cx;
  v = K.fy * p.y() / p.z() + K.cy;
}

// Bilinear sample of an 8-bit RGB image (coordinates clamped to the pixel centres).
inline void bilinear(const View& img, double x, double y, double out[3]) {
  x = std::clamp(x, 0.0, double(img.width - 1));
  y = std::clamp(y, 0.0, double(img.height - 1));
  const int x0 = std::min(int(x), img.width - 2), y0 = std::min(int(y), img.height - 2);
  const double ax = x - x0, ay = y - y0;
  for (int c = 0; c < 3; ++c) {
    auto at = [&](int xx, int yy) { return double(img.rgb[(size_t(yy) * img.width + xx) * 3 + c]); };
    out[c] = (1 - ay) * ((1 - ax) * at(x0, y0) + ax * at(x0 + 1, y0)) + ay * ((1 - ax) * at(x0, y0 + 1) + ax * at(x0 + 1, y0 + 1));
  }
}

inline double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, size_t(q * double(v.size())))];
}

// A fresh folder under the system temp dir, removed at the end of the test.
class TempDir {
 public:
  TempDir() {
    static std::atomic<int> n{0};
    path_ = fs::temp_directory_path() / ("epc-synth-test-" + std::to_string(::getpid()) + "-" + std::to_string(n++));
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

}  // namespace epc::data::synth::test
