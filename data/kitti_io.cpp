#include "data/kitti_io.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <fstream>

#include "data/png_codec.hpp"
#include "data/text_parse.hpp"
#include "engine/error.hpp"


namespace epc::data {
namespace {

std::string layout_of(const PngPixels& p) {
  return p.stored.palette ? std::to_string(p.stored.bit_depth) + "-bit palette"
                          : describe_png_layout(p.stored.channels, p.stored.bit_depth);
}

void check_size(const std::filesystem::path& file, int width, int height, size_t n, const char* what) {
  if (width <= 0 || height <= 0) throw Error(file.string() + ": cannot write an empty " + what);
  if (n != size_t(width) * size_t(height))
    throw Error(file.string() + ": " + what + " of " + std::to_string(width) + "x" + std::to_string(height) +
                " holds " + std::to_string(n) + " values, not " + std::to_string(size_t(width) * size_t(height)));
}

std::string at(int x, int y) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "(%d, %d)", x, y);
  return buf;
}

// Flow component -> KITTI's uint16: round(value * 64 + 2^15), clamped to [0, 65535] as the
// devkit clamps (so |flow| beyond 512 px saturates).
uint16_t encode_flow_component(double v) {
  const double q = std::nearbyint(v * 64.0 + 32768.0);
  return static_cast<uint16_t>(std::clamp(q, 0.0, 65535.0));
}

}  // namespace

ImageRGB read_png_rgb(const std::filesystem::path& file) {
  PngPixels p = png_decode(file);
  if (p.bit_depth != 8)
    throw Error(file.string() + ": " + layout_of(p) +
                " PNG where an 8-bit image was expected (a disparity, depth or flow map?)");
  ImageRGB img;
  img.width = p.width;
  img.height = p.height;
  if (p.channels == 3) {  // the common case: hand the decoded buffer over
    img.rgb = std::move(p.data8);
    return img;
  }
  const size_t n = size_t(p.width) * size_t(p.height);
  img.rgb.resize(n * 3);
  const uint8_t* s = p.data8.data();
  uint8_t* d = img.rgb.data();
  switch (p.channels) {
    case 1:
      for (size_t i = 0; i < n; ++i) d[3 * i] = d[3 * i + 1] = d[3 * i + 2] = s[i];
      break;
    case 2:
      for (size_t i = 0; i < n; ++i) d[3 * i] = d[3 * i + 1] = d[3 * i + 2] = s[2 * i];
      break;
    case 3:
      std::copy(s, s + 3 * n, d);
      break;
    case 4:
      for (size_t i = 0; i < n; ++i) {
        d[3 * i] = s[4 * i];
        d[3 * i + 1] = s[4 * i + 1];
        d[3 * i + 2] = s[4 * i + 2];
      }
      break;
    default:
      throw Error(file.string() + ": unsupported PNG layout " + layout_of(p));
  }
  return img;
}

void write_png_rgb(const std::filesystem::path& file, const ImageRGB& image) {
  if (image.width <= 0 || image.height <= 0) throw Error(file.string() + ": cannot write an empty image");
  if (image.rgb.size() != size_t(image.width) * size_t(image.height) * 3)
    throw Error(file.string() + ": RGB image of " + std::to_string(image.width) + "x" +
                std::to_string(image.height) + " holds " + std::to_string(image.rgb.size()) + " bytes, not w*h*3");
  png_encode(file, image.width, image.height, 3, 8, image.rgb.data(), nullptr);
}

ScalarMap read_kitti_scalar_png(const std::filesystem::path& file) {
  const PngPixels p = png_decode(file);
  if (p.stored.palette || p.stored.bit_depth != 16 || p.stored.channels != 1)
    throw Error(file.string() + ": " + layout_of(p) +
                " PNG where a KITTI disparity/depth map (16-bit grey, 1 channel) was expected");
  ScalarMap m;
  m.width = p.width;
  m.height = p.height;
  m.values.resize(p.data16.size());
  for (size_t i = 0; i < p.data16.size(); ++i) m.values[i] = float(p.data16[i]) / 256.0f;
  return m;
}

void write_kitti_scalar_png(const std::filesystem::path& file, const ScalarMap& map) {
  check_size(file, map.width, map.height, map.values.size(), "scalar map");
  std::vector<uint16_t> q(map.values.size());
  for (size_t i = 0; i < q.size(); ++i) {
    const float v = map.values[i];
    const int x = int(i % size_t(map.width)), y = int(i / size_t(map.width));
    if (!std::isfinite(v))
      throw Error(file.string() + ": non-finite value at " + at(x, y) + " (write 0 for invalid pixels)");
    if (v <= 0.0f) {
      q[i] = 0;  // 0 (or negative, the devkit's in-memory invalid) = invalid
      continue;
    }
    const double r = std::nearbyint(double(v) * 256.0);
    if (r > 65535.0)
      throw Error(file.string() + ": value " + std::to_string(v) + " at " + at(x, y) +
                  " exceeds the KITTI uint16/256 range (max 255.996)");
    q[i] = static_cast<uint16_t>(std::max(r, 1.0));  // a tiny positive value stays valid (devkit: max(v*256, 1))
  }
  png_encode(file, map.width, map.height, 1, 16, nullptr, q.data());
}

FlowMap read_kitti_flow_png(const std::filesystem::path& file) {
  const PngPixels p = png_decode(file);
  if (p.stored.palette || p.stored.bit_depth != 16 || p.stored.channels != 3)
    throw Error(file.string() + ": " + layout_of(p) +
                " PNG where a KITTI flow map (16-bit RGB, 3 channels) was expected");
  FlowMap f;
  f.width = p.width;
  f.height = p.height;
  const size_t n = size_t(p.width) * size_t(p.height);
  f.u.assign(n, 0.0f);
  f.v.assign(n, 0.0f);
  f.valid.assign(n, 0);
  for (size_t i = 0; i < n; ++i) {
    const uint16_t r = p.data16[3 * i], g = p.data16[3 * i + 1], b = p.data16[3 * i + 2];
    if (b > 0) {
      f.u[i] = (float(r) - 32768.0f) / 64.0f;
      f.v[i] = (float(g) - 32768.0f) / 64.0f;
      f.valid[i] = 1;
    }
  }
  return f;
}

void write_kitti_flow_png(const std::filesystem::path& file, const FlowMap& flow) {
  check_size(file, flow.width, flow.height, flow.u.size(), "flow map (u)");
  check_size(file, flow.width, flow.height, flow.v.size(), "flow map (v)");
  check_size(file, flow.width, flow.height, flow.valid.size(), "flow map (valid)");
  std::vector<uint16_t> q(flow.u.size() * 3, 0);
  for (size_t i = 0; i < flow.u.size(); ++i) {
    if (!flow.valid[i]) continue;  // (0, 0, 0), as the devkit writes invalid pixels
    if (!std::isfinite(flow.u[i]) || !std::isfinite(flow.v[i]))
      throw Error(file.string() + ": non-finite flow at valid pixel " +
                  at(int(i % size_t(flow.width)), int(i / size_t(flow.width))));
    q[3 * i] = encode_flow_component(flow.u[i]);
    q[3 * i + 1] = encode_flow_component(flow.v[i]);
    q[3 * i + 2] = 1;
  }
  png_encode(file, flow.width, flow.height, 3, 16, nullptr, q.data());
}

LabelMap read_obj_map_png(const std::filesystem::path& file) {
  const PngPixels p = png_decode(file);
  if (p.stored.palette || p.stored.channels != 1 || (p.stored.bit_depth != 8 && p.stored.bit_depth != 16))
    throw Error(file.string() + ": " + layout_of(p) + " PNG where an object map (8- or 16-bit grey) was expected");
  LabelMap m;
  m.width = p.width;
  m.height = p.height;
  if (p.bit_depth == 8)
    m.labels.assign(p.data8.begin(), p.data8.end());
  else
    m.labels = p.data16;
  return m;
}

void write_obj_map_png(const std::filesystem::path& file, const LabelMap& map) {
  check_size(file, map.width, map.height, map.labels.size(), "label map");
  const uint16_t max_label = map.labels.empty() ? 0 : *std::max_element(map.labels.begin(), map.labels.end());
  if (max_label <= 255) {
    std::vector<uint8_t> q(map.labels.begin(), map.labels.end());  // fits: checked above
    png_encode(file, map.width, map.height, 1, 8, q.data(), nullptr);
  } else {
    png_encode(file, map.width, map.height, 1, 16, nullptr, map.labels.data());
  }
}

std::vector<Eigen::Isometry3d> read_kitti_poses(const std::filesystem::path& file) {
  const std::vector<std::string> lines = text::read_lines(file);
  size_t last = lines.size();
  while (last > 0 && text::trim(lines[last - 1]).empty()) --last;  // trailing blank lines are fine
  std::vector<Eigen::Isometry3d> poses;
  poses.reserve(last);
  for (size_t i = 0; i < last; ++i) {
    const auto toks = text::split_ws(lines[i]);
    if (toks.empty()) throw Error(text::where(file, i) + ": empty line inside the pose list");
    if (toks.size() != 12)
      throw Error(text::where(file, i) + ": " + std::to_string(toks.size()) +
                  " numbers, a KITTI pose line has 12 (3x4 row-major)");
    Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
    for (size_t k = 0; k < 12; ++k)
      if (!text::parse_double(toks[k], p.matrix()(k / 4, k % 4)))
        throw Error(text::where(file, i) + ": '" + printable(toks[k]) + "' is not a number");
    poses.push_back(p);
  }
  return poses;
}

void write_kitti_poses(const std::filesystem::path& file, const std::vector<Eigen::Isometry3d>& poses) {
  std::string out;
  out.reserve(poses.size() * 12 * 24);
  for (size_t i = 0; i < poses.size(); ++i) {
    for (size_t k = 0; k < 12; ++k) {
      const double v = poses[i].matrix()(k / 4, k % 4);
      if (!std::isfinite(v)) throw Error(file.string() + ": pose " + std::to_string(i) + " has a non-finite entry");
      if (k) out += ' ';
      out += text::format_double(v);  // shortest exact text: reads back bit for bit
    }
    out += '\n';
  }
  std::ofstream f(file, std::ios::binary | std::ios::trunc);
  if (!f) throw Error(file.string() + ": cannot open for writing");
  f.write(out.data(), std::streamsize(out.size()));
  f.close();
  if (!f) throw Error(file.string() + ": write error (disk full?)");
}

ImageRGB read_image_rgb(const std::filesystem::path& file) {
  std::string ext = file.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  if (ext == ".png") return read_png_rgb(file);
  if (ext == ".jpg" || ext == ".jpeg") return read_jpeg_rgb(file);
  throw Error(file.string() + ": unsupported image format '" + ext + "' (PNG and JPEG are read)");
}

std::array<int, 2> read_png_size(const std::filesystem::path& file) {
  const PngHeader h = png_read_header(file);
  return {h.width, h.height};
}

}  // namespace epc::data
