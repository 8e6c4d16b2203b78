#include "data/maps.hpp"

#include <algorithm>
#include <cmath>

#include "engine/error.hpp"

namespace epc::data {
namespace {

// The two source taps and the weight of the second for every destination index of one axis.
struct Taps {
  std::vector<int> i0, i1;
  std::vector<float> w1;
};

Taps axis_taps(int src, int dst) {
  Taps t;
  t.i0.resize(size_t(dst));
  t.i1.resize(size_t(dst));
  t.w1.resize(size_t(dst));
  const double scale = double(src) / double(dst);
  for (int x = 0; x < dst; ++x) {
    const double s = std::clamp((x + 0.5) * scale - 0.5, 0.0, double(src - 1));
    const int i0 = int(std::floor(s));
    t.i0[size_t(x)] = i0;
    t.i1[size_t(x)] = std::min(i0 + 1, src - 1);
    t.w1[size_t(x)] = float(s - i0);
  }
  return t;
}

void check(const Map& map, int width, int height) {
  if (map.width <= 0 || map.height <= 0 || map.data.size() != map.plane() * size_t(map.channels))
    throw Error("resize: malformed map " + std::to_string(map.width) + "x" + std::to_string(map.height));
  if (width <= 0 || height <= 0)
    throw Error("resize: target size " + std::to_string(width) + "x" + std::to_string(height) + " is empty");
}

template <class Sample>
Map resample(const Map& map, int width, int height, Sample sample) {
  check(map, width, height);
  const Taps tx = axis_taps(map.width, width), ty = axis_taps(map.height, height);
  Map out(width, height, map.channels);
  for (int c = 0; c < map.channels; ++c)
    for (int y = 0; y < height; ++y)
      for (int x = 0; x < width; ++x)
        out.at(c, y, x) = sample(c, ty.i0[size_t(y)], ty.i1[size_t(y)], ty.w1[size_t(y)], tx.i0[size_t(x)],
                                 tx.i1[size_t(x)], tx.w1[size_t(x)]);
  return out;
}

}  // namespace

Map resize_bilinear(const Map& map, int width, int height) {
  if (map.width == width && map.height == height) return map;
  return resample(map, width, height, [&](int c, int y0, int y1, float wy, int x0, int x1, float wx) {
    const float top = map.at(c, y0, x0) * (1 - wx) + map.at(c, y0, x1) * wx;
    const float bottom = map.at(c, y1, x0) * (1 - wx) + map.at(c, y1, x1) * wx;
    return top * (1 - wy) + bottom * wy;
  });
}

Map resize_valid(const Map& map, int width, int height) {
  return resample(map, width, height, [&](int c, int y0, int y1, float wy, int x0, int x1, float wx) {
    const float w[4] = {(1 - wy) * (1 - wx), (1 - wy) * wx, wy * (1 - wx), wy * wx};
    const float v[4] = {map.at(c, y0, x0), map.at(c, y0, x1), map.at(c, y1, x0), map.at(c, y1, x1)};
    float sum = 0, weight = 0;
    for (int k = 0; k < 4; ++k)
      if (v[k] > 0 && std::isfinite(v[k])) {
        sum += w[k] * v[k];
        weight += w[k];
      }
    return weight >= 0.5f ? sum / weight : 0.0f;
  });
}

Map resize_flow(const Map& flow, int width, int height) {
  if (flow.channels != 2) throw Error("resize_flow: expected a [2,H,W] flow, got " + std::to_string(flow.channels) + " channels");
  Map out = resize_bilinear(flow, width, height);
  const float su = float(width) / float(flow.width), sv = float(height) / float(flow.height);
  const size_t n = out.plane();
  for (size_t i = 0; i < n; ++i) {
    out.data[i] *= su;
    out.data[n + i] *= sv;
  }
  return out;
}

}  // namespace epc::data
