#pragma once
// Helpers of the inference tests: temporary folders, a tiny random checkpoint, synthetic frames.
#include <cstdint>
#include <filesystem>
#include <string>
#include <unistd.h>

#include "data/kitti_io.hpp"
#include "nets/model.hpp"
#include "tests/support/test_env.hpp"

namespace epc::infer::test {

// A fresh folder under the system temp folder, removed when the object dies.
class TempDir {
 public:
  explicit TempDir(const std::string& name)
      : path_(std::filesystem::temp_directory_path() / ("epc_infer_" + name + "_" + std::to_string(::getpid()))) {
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& s) const { return path_ / s; }

 private:
  std::filesystem::path path_;
};

// The tiny configuration of the tests: 128x64, every width 0.25.
inline nets::ModelConfig tiny_config() {
  nets::ModelConfig c;
  c.height = 64;
  c.width = 128;
  c.depth_width = c.motion_width = c.flow_width = 0.25;
  return c;
}

inline std::filesystem::path make_checkpoint(const std::filesystem::path& file, const nets::ModelConfig& c = tiny_config(),
                                             uint64_t seed = 1) {
  nets::Model m(epc::test::ctx(), c);
  m.init(seed);
  m.save(file);
  return file;
}

// A textured frame that drifts `shift` pixels to the left per frame index (some motion).
inline data::ImageRGB synthetic_frame(int width, int height, int index, int shift = 2) {
  data::ImageRGB img;
  img.width = width;
  img.height = height;
  img.rgb.resize(size_t(width) * size_t(height) * 3);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const int u = x + shift * index;
      const uint32_t h = uint32_t(u / 4) * 2654435761u ^ uint32_t(y / 4) * 40503u;
      uint8_t* p = &img.rgb[(size_t(y) * size_t(width) + size_t(x)) * 3];
      p[0] = uint8_t((u * 3 + y) & 255);
      p[1] = uint8_t(h >> 24);
      p[2] = uint8_t((y * 255) / height);
    }
  return img;
}

}  // namespace epc::infer::test
