#include "data/colormaps.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "engine/error.hpp"

namespace epc::data {
namespace {

uint8_t unit_to_byte(double v) { return uint8_t(std::lround(std::clamp(v, 0.0, 1.0) * 255.0)); }

struct Wheel {
  std::vector<std::array<float, 3>> colors;
  Wheel() {
    // Segment lengths of the Middlebury colour wheel, chosen for perceptual uniformity.
    const int RY = 15, YG = 6, GC = 4, CB = 11, BM = 13, MR = 6;
    auto ramp = [](int i, int n) { return std::floor(255.0f * float(i) / float(n)); };
    for (int i = 0; i < RY; ++i) colors.push_back({255, ramp(i, RY), 0});
    for (int i = 0; i < YG; ++i) colors.push_back({255 - ramp(i, YG), 255, 0});
    for (int i = 0; i < GC; ++i) colors.push_back({0, 255, ramp(i, GC)});
    for (int i = 0; i < CB; ++i) colors.push_back({0, 255 - ramp(i, CB), 255});
    for (int i = 0; i < BM; ++i) colors.push_back({ramp(i, BM), 0, 255});
    for (int i = 0; i < MR; ++i) colors.push_back({255, 0, 255 - ramp(i, MR)});
  }
};

const Wheel& wheel() {
  static const Wheel w;
  return w;
}

void check_map(const Map& m, int channels, const char* what) {
  if (m.channels != channels || m.width <= 0 || m.height <= 0 || m.data.size() != m.plane() * size_t(channels))
    throw Error(std::string(what) + ": expected a [" + std::to_string(channels) + ",H,W] map");
}

ImageRGB blank(const Map& m) {
  ImageRGB img;
  img.width = m.width;
  img.height = m.height;
  img.rgb.assign(m.plane() * 3, 0);
  return img;
}

}  // namespace

RGB8 magma(float t) {
  static const double c[7][3] = {
      {-0.002136485053939582, -0.000749655052795221, -0.005386127855323933},
      {0.2516605407371642, 0.6775232436837668, 2.494026599312351},
      {8.353717279216625, -3.577719514958484, 0.3144679030132573},
      {-27.66873308576866, 14.26473078096533, -13.64921318813922},
      {52.17613981234068, -27.94360607168351, 12.94416944238394},
      {-50.76852536473588, 29.04658282127291, 4.23415299384598},
      {18.65570506591883, -11.48977351997711, -5.601961508734096}};
  const double x = std::isfinite(t) ? std::clamp(double(t), 0.0, 1.0) : 0.0;
  RGB8 out{};
  for (int k = 0; k < 3; ++k) {
    double v = c[6][k];
    for (int i = 5; i >= 0; --i) v = v * x + c[i][k];
    out[size_t(k)] = unit_to_byte(v);
  }
  return out;
}

ImageRGB colorize_depth(const Map& depth) {
  check_map(depth, 1, "colorize_depth");
  std::vector<float> inv(depth.data.size());
  for (size_t i = 0; i < inv.size(); ++i) {
    const float d = depth.data[i];
    inv[i] = (d > 0 && std::isfinite(d)) ? 1.0f / d : 0.0f;
  }
  std::vector<float> sorted = inv;
  const size_t p95 = size_t(0.95 * double(sorted.size() - 1));
  std::nth_element(sorted.begin(), sorted.begin() + long(p95), sorted.end());
  const float vmax = sorted[p95];
  const float vmin = *std::min_element(inv.begin(), inv.end());
  const float span = vmax > vmin ? vmax - vmin : 1.0f;
  ImageRGB img = blank(depth);
  for (size_t i = 0; i < inv.size(); ++i) {
    const RGB8 c = magma((inv[i] - vmin) / span);
    std::copy(c.begin(), c.end(), img.rgb.begin() + long(3 * i));
  }
  return img;
}

RGB8 flow_wheel_color(float u, float v) {
  if (!std::isfinite(u) || !std::isfinite(v)) return {0, 0, 0};
  const auto& colors = wheel().colors;
  const int n = int(colors.size());
  const double rad = std::sqrt(double(u) * u + double(v) * v);
  const double a = std::atan2(-double(v), -double(u)) / std::numbers::pi;  // (-1, 1]
  const double fk = (a + 1.0) / 2.0 * (n - 1);
  const int k0 = std::clamp(int(std::floor(fk)), 0, n - 1);
  const int k1 = (k0 + 1) % n;
  const double f = fk - k0;
  RGB8 out{};
  for (size_t c = 0; c < 3; ++c) {
    double col = ((1 - f) * colors[size_t(k0)][c] + f * colors[size_t(k1)][c]) / 255.0;
    col = rad <= 1.0 ? 1.0 - rad * (1.0 - col) : col * 0.75;
    out[c] = uint8_t(std::floor(255.0 * std::clamp(col, 0.0, 1.0)));
  }
  return out;
}

ImageRGB colorize_flow(const Map& flow, float max_radius) {
  check_map(flow, 2, "colorize_flow");
  const size_t n = flow.plane();
  const float* u = flow.data.data();
  const float* v = u + n;
  if (max_radius <= 0) {
    for (size_t i = 0; i < n; ++i)
      if (std::isfinite(u[i]) && std::isfinite(v[i])) max_radius = std::max(max_radius, std::hypot(u[i], v[i]));
  }
  const float norm = 1.0f / (max_radius + 1e-5f);  // flow_vis' epsilon: a zero field stays white
  ImageRGB img = blank(flow);
  for (size_t i = 0; i < n; ++i) {
    const RGB8 c = flow_wheel_color(u[i] * norm, v[i] * norm);
    std::copy(c.begin(), c.end(), img.rgb.begin() + long(3 * i));
  }
  return img;
}

ImageRGB colorize_motion(const Map& motion, float range) {
  check_map(motion, 3, "colorize_motion");
  if (!(range > 0)) throw Error("colorize_motion: range must be positive");
  const size_t n = motion.plane();
  ImageRGB img = blank(motion);
  for (size_t i = 0; i < n; ++i)
    for (size_t c = 0; c < 3; ++c) {
      const float m = motion.data[c * n + i];
      const float s = std::isfinite(m) ? std::clamp(m / range, -1.0f, 1.0f) : 0.0f;
      img.rgb[3 * i + c] = uint8_t(std::lround(128.0f + 127.0f * s));
    }
  return img;
}

}  // namespace epc::data
