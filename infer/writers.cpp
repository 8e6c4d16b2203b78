#include "infer/writers.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>
#include <system_error>
#include <vector>

#include "data/png_codec.hpp"
#include "engine/error.hpp"

namespace fs = std::filesystem;

namespace epc::infer {
namespace {

void make_parent(const fs::path& file) {
  if (!file.has_parent_path()) return;
  std::error_code ec;
  fs::create_directories(file.parent_path(), ec);
  if (ec) throw Error(file.parent_path().string() + ": cannot create folder: " + ec.message());
}

void require_channels(const fs::path& file, const data::Map& map, int channels) {
  if (map.channels != channels || map.data.size() != map.plane() * size_t(channels) || map.width <= 0 ||
      map.height <= 0)
    throw Error(file.string() + ": expected a " + std::to_string(channels) + "-channel map, got " +
                std::to_string(map.channels) + " channels at " + std::to_string(map.width) + "x" +
                std::to_string(map.height));
}

float unit(float v) { return std::isfinite(v) ? std::clamp(v, 0.0f, 1.0f) : 0.0f; }

}  // namespace

void write_kitti_scalar(const fs::path& file, const data::Map& map) {
  require_channels(file, map, 1);
  data::ScalarMap m;
  m.width = map.width;
  m.height = map.height;
  m.values.resize(map.data.size());
  for (size_t i = 0; i < m.values.size(); ++i) {
    const float v = map.data[i];
    m.values[i] = (std::isfinite(v) && v > 0) ? std::min(v, kMaxKittiValue) : 0.0f;
  }
  make_parent(file);
  data::write_kitti_scalar_png(file, m);
}

void write_kitti_flow(const fs::path& file, const data::Map& flow) {
  require_channels(file, flow, 2);
  data::FlowMap f;
  f.width = flow.width;
  f.height = flow.height;
  const size_t n = flow.plane();
  f.u.resize(n);
  f.v.resize(n);
  f.valid.assign(n, 1);
  for (size_t i = 0; i < n; ++i) {
    const float u = flow.data[i], v = flow.data[n + i];
    if (!std::isfinite(u) || !std::isfinite(v)) {
      f.valid[i] = 0;
      continue;
    }
    f.u[i] = u;
    f.v[i] = v;
  }
  make_parent(file);
  data::write_kitti_flow_png(file, f);
}

void write_grey8(const fs::path& file, const data::Map& map) {
  require_channels(file, map, 1);
  std::vector<uint8_t> px(map.data.size());
  for (size_t i = 0; i < px.size(); ++i) px[i] = uint8_t(std::lround(255.0f * unit(map.data[i])));
  make_parent(file);
  data::png_encode(file, map.width, map.height, 1, 8, px.data(), nullptr);
}

void write_grey16_unit(const fs::path& file, const data::Map& map) {
  require_channels(file, map, 1);
  std::vector<uint16_t> px(map.data.size());
  for (size_t i = 0; i < px.size(); ++i) px[i] = uint16_t(std::lround(65535.0f * unit(map.data[i])));
  make_parent(file);
  data::png_encode(file, map.width, map.height, 1, 16, nullptr, px.data());
}

void write_rgb(const fs::path& file, const data::ImageRGB& image) {
  make_parent(file);
  data::write_png_rgb(file, image);
}

data::Map disparity_from_depth(const data::Map& depth, double fx, double baseline) {
  data::Map out(depth.width, depth.height, 1);
  const double fb = fx * baseline;
  for (size_t i = 0; i < out.data.size(); ++i) {
    const float d = depth.data[i];
    out.data[i] = (d > 0 && std::isfinite(d)) ? float(fb / double(d)) : 0.0f;
  }
  return out;
}

data::Map channel_norm(const data::Map& map) {
  data::Map out(map.width, map.height, 1);
  const size_t n = map.plane();
  for (size_t i = 0; i < n; ++i) {
    double s = 0;
    for (int c = 0; c < map.channels; ++c) {
      const double v = map.data[size_t(c) * n + i];
      s += v * v;
    }
    out.data[i] = float(std::sqrt(s));
  }
  return out;
}

data::Map residual_flow(const data::Map& depth, const data::Map& flow, const Eigen::Isometry3d& T,
                        const data::Intrinsics& k) {
  if (depth.channels != 1 || flow.channels != 2 || depth.width != flow.width || depth.height != flow.height)
    throw Error("residual_flow: depth " + std::to_string(depth.width) + "x" + std::to_string(depth.height) + "x" +
                std::to_string(depth.channels) + " and flow " + std::to_string(flow.width) + "x" +
                std::to_string(flow.height) + "x" + std::to_string(flow.channels) + " do not match");
  data::Map out(depth.width, depth.height, 1);
  const size_t n = depth.plane();
  for (int y = 0; y < depth.height; ++y)
    for (int x = 0; x < depth.width; ++x) {
      const size_t i = size_t(y) * size_t(depth.width) + size_t(x);
      const double d = depth.data[i];
      if (!(d > 0) || !std::isfinite(d)) continue;
      const Eigen::Vector3d X = T * Eigen::Vector3d(d * (x - k.cx) / k.fx, d * (y - k.cy) / k.fy, d);
      if (!(X.z() > 0)) continue;
      const double u = k.fx * X.x() / X.z() + k.cx - x, v = k.fy * X.y() / X.z() + k.cy - y;
      out.data[i] = float(std::hypot(double(flow.data[i]) - u, double(flow.data[n + i]) - v));
    }
  return out;
}

size_t write_ply(const fs::path& file, const data::Map& depth, const data::ImageRGB& colour, const data::Intrinsics& k) {
  require_channels(file, depth, 1);
  if (colour.width != depth.width || colour.height != depth.height)
    throw Error(file.string() + ": colour image " + std::to_string(colour.width) + "x" + std::to_string(colour.height) +
                " does not match the depth map " + std::to_string(depth.width) + "x" + std::to_string(depth.height));
  if (!(k.fx != 0 && k.fy != 0)) throw Error(file.string() + ": degenerate intrinsics (fx or fy is 0)");
  static_assert(std::endian::native == std::endian::little, "the PLY writer stores host floats as little-endian");
  constexpr size_t kVertexBytes = 3 * sizeof(float) + 3;
  std::vector<char> body;
  body.reserve(depth.plane() * kVertexBytes);
  size_t count = 0;
  for (int y = 0; y < depth.height; ++y)
    for (int x = 0; x < depth.width; ++x) {
      const float d = depth.at(0, y, x);
      if (!(d > 0 && std::isfinite(d))) continue;
      const float xyz[3] = {float((x - k.cx) / k.fx * d), float((y - k.cy) / k.fy * d), d};
      const char* p = reinterpret_cast<const char*>(xyz);
      body.insert(body.end(), p, p + sizeof xyz);
      const size_t px = (size_t(y) * size_t(colour.width) + size_t(x)) * 3;
      for (size_t c = 0; c < 3; ++c) body.push_back(char(colour.rgb[px + c]));
      ++count;
    }
  make_parent(file);
  const fs::path tmp = file.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) throw Error(file.string() + ": cannot open for writing");
    out << "ply\nformat binary_little_endian 1.0\ncomment written by epc-infer (camera frame, metres)\n"
        << "element vertex " << count << "\n"
        << "property float x\nproperty float y\nproperty float z\n"
        << "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n";
    out.write(body.data(), std::streamsize(body.size()));
    if (!out) throw Error(file.string() + ": write failed");
  }
  std::error_code ec;
  fs::rename(tmp, file, ec);
  if (ec) throw Error(file.string() + ": cannot rename the temporary file: " + ec.message());
  return count;
}

}  // namespace epc::infer
