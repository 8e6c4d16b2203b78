#include "eval/error_maps.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "engine/error.hpp"

namespace epc::eval {

namespace {

struct LogColourBin {
  double lo, hi;
  uint8_t r, g, b;
};
// The devkit's LC table (log_colormap.h).
constexpr std::array<LogColourBin, 10> kLogColours{{{0, 0.0625, 49, 54, 149},
                                                     {0.0625, 0.125, 69, 117, 180},
                                                     {0.125, 0.25, 116, 173, 209},
                                                     {0.25, 0.5, 171, 217, 233},
                                                     {0.5, 1, 224, 243, 248},
                                                     {1, 2, 254, 224, 144},
                                                     {2, 4, 253, 174, 97},
                                                     {4, 8, 244, 109, 67},
                                                     {8, 16, 215, 48, 39},
                                                     {16, 1e9, 165, 0, 38}}};

double normalised_error(double err, double magnitude) { return std::min(err / 3.0, 20.0 * err / magnitude); }

void paint(data::ImageRGB& im, size_t i, double n, bool dim) {
  auto c = log_error_colour(n);
  for (size_t k = 0; k < 3; ++k) im.rgb[3 * i + k] = dim ? uint8_t(c[k] / 2) : c[k];
}

template <class A, class B>
void check_same_size(const A& a, const B& b, const char* what) {
  if (a.width != b.width || a.height != b.height)
    throw Error(std::string(what) + " error image: prediction " + std::to_string(a.width) + "x" +
                std::to_string(a.height) + ", ground truth " + std::to_string(b.width) + "x" + std::to_string(b.height));
}

}  // namespace

std::array<uint8_t, 3> log_error_colour(double n) {
  for (const auto& bin : kLogColours)
    if (n >= bin.lo && n < bin.hi) return {bin.r, bin.g, bin.b};
  const auto& last = kLogColours.back();
  return {last.r, last.g, last.b};  // beyond the last bound (or NaN): the worst colour
}

data::ImageRGB disparity_error_image(const data::ScalarMap& pred, const data::ScalarMap& gt_occ,
                                     const data::ScalarMap* gt_noc) {
  check_same_size(pred, gt_occ, "disparity");
  if (gt_noc) check_same_size(*gt_noc, gt_occ, "disparity (noc)");
  auto im = data::black_image(gt_occ.width, gt_occ.height);
  for (size_t i = 0; i < gt_occ.values.size(); ++i) {
    const double g = gt_occ.values[i];
    if (!(g > 0)) continue;
    const double err = std::abs(double(pred.values[i]) - g);
    paint(im, i, normalised_error(err, g), gt_noc && !(gt_noc->values[i] > 0));
  }
  return im;
}

data::ImageRGB flow_error_image(const data::FlowMap& pred, const data::FlowMap& gt_occ, const data::FlowMap* gt_noc) {
  check_same_size(pred, gt_occ, "flow");
  if (gt_noc) check_same_size(*gt_noc, gt_occ, "flow (noc)");
  auto im = data::black_image(gt_occ.width, gt_occ.height);
  for (size_t i = 0; i < gt_occ.valid.size(); ++i) {
    if (!gt_occ.valid[i]) continue;
    const double gu = gt_occ.u[i], gv = gt_occ.v[i];
    const double err = std::hypot(double(pred.u[i]) - gu, double(pred.v[i]) - gv);
    paint(im, i, normalised_error(err, std::hypot(gu, gv)), gt_noc && !gt_noc->valid[i]);
  }
  return im;
}

data::ImageRGB depth_error_image(const float* pred, const float* gt, int width, int height, float min_depth,
                                 float max_depth) {
  auto im = data::black_image(width, height);
  for (size_t i = 0; i < size_t(width) * size_t(height); ++i) {
    const double g = gt[i];
    if (!(std::isfinite(g) && g > min_depth && g < max_depth)) continue;
    paint(im, i, 20.0 * std::abs(double(pred[i]) - g) / g, false);
  }
  return im;
}

}  // namespace epc::eval
