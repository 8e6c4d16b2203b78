#include "eval/flow_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "engine/error.hpp"

namespace epc::eval {

namespace {

void record(RegionRates& r, bool outlier, const data::LabelMap* obj_map, size_t i) {
  r.all.add(outlier);
  if (!obj_map) return;
  (obj_map->labels[i] > 0 ? r.fg : r.bg).add(outlier);
}

template <class Map>
void check_size(const Map* map, const char* what, int width, int height) {
  if (map && (map->width != width || map->height != height))
    throw Error(std::string("scene flow: ") + what + " is " + std::to_string(map->width) + "x" +
                std::to_string(map->height) + ", the ground truth " + std::to_string(width) + "x" +
                std::to_string(height));
}

// The devkit's two passes on any map. valid(i): pixel i holds a value; copy(i, j): pixel i
// takes pixel j's value (and is valid); fill_min(i, a, b): pixel i takes the smaller of
// pixels a's and b's values (per component).
template <class Valid, class Copy, class FillMin>
void fill_background(int width, int height, Valid valid, Copy copy, FillMin fill_min) {
  auto at = [width](int x, int y) { return size_t(y) * size_t(width) + size_t(x); };
  for (int y = 0; y < height; ++y) {
    int first = -1, last = -1;  // the row's first and latest valid pixel
    for (int x = 0; x < width; ++x) {
      if (!valid(at(x, y))) continue;
      for (int g = last + 1; last >= 0 && g < x; ++g) fill_min(at(g, y), at(last, y), at(x, y));
      if (first < 0) first = x;
      last = x;
    }
    if (first < 0) continue;
    for (int x = 0; x < first; ++x) copy(at(x, y), at(first, y));
    for (int x = last + 1; x < width; ++x) copy(at(x, y), at(last, y));
  }
  for (int x = 0; x < width; ++x) {
    int first = -1, last = -1;
    for (int y = 0; y < height; ++y)
      if (valid(at(x, y))) {
        if (first < 0) first = y;
        last = y;
      }
    if (first < 0) continue;
    for (int y = 0; y < first; ++y) copy(at(x, y), at(x, first));
    for (int y = last + 1; y < height; ++y) copy(at(x, y), at(x, last));
  }
}

}  // namespace

void interpolate_background(data::ScalarMap& m) {
  std::vector<float>& d = m.values;
  fill_background(
      m.width, m.height, [&](size_t i) { return d[i] > 0; }, [&](size_t i, size_t j) { d[i] = d[j]; },
      [&](size_t i, size_t a, size_t b) { d[i] = std::min(d[a], d[b]); });
  for (float& v : d)
    if (v <= 0) v = -1.0f;  // still invalid: the devkit's stored value, which it scores
}

void interpolate_background(data::FlowMap& f) {
  fill_background(
      f.width, f.height, [&](size_t i) { return f.valid[i] != 0; },
      [&](size_t i, size_t j) {
        f.u[i] = f.u[j];
        f.v[i] = f.v[j];
        f.valid[i] = 1;
      },
      [&](size_t i, size_t a, size_t b) {
        f.u[i] = std::min(f.u[a], f.u[b]);
        f.v[i] = std::min(f.v[a], f.v[b]);
        f.valid[i] = 1;
      });
  for (size_t i = 0; i < f.valid.size(); ++i)
    if (!f.valid[i]) f.u[i] = f.v[i] = 0.0f;  // still invalid: scored as (0, 0), as the devkit does
}

void SceneFlowAccumulator::add(const SceneFlowFrame& f) {
  int width = 0, height = 0;
  if (f.gt_disp0) width = f.gt_disp0->width, height = f.gt_disp0->height;
  else if (f.gt_disp1) width = f.gt_disp1->width, height = f.gt_disp1->height;
  else if (f.gt_flow) width = f.gt_flow->width, height = f.gt_flow->height;
  else return;
  check_size(f.gt_disp0, "disp_occ_0", width, height);
  check_size(f.gt_disp1, "disp_occ_1", width, height);
  check_size(f.gt_flow, "flow_occ", width, height);
  check_size(f.obj_map, "obj_map", width, height);
  check_size(f.pred_disp0, "the predicted disparity", width, height);
  check_size(f.pred_disp1, "the predicted next disparity", width, height);
  check_size(f.pred_flow, "the predicted flow", width, height);

  const bool d1 = f.gt_disp0 && f.pred_disp0, d2 = f.gt_disp1 && f.pred_disp1, fl = f.gt_flow && f.pred_flow;
  const size_t n = size_t(width) * size_t(height);
  for (size_t i = 0; i < n; ++i) {
    bool valid1 = false, valid2 = false, validf = false, out1 = false, out2 = false, outf = false;
    if (d1 && f.gt_disp0->values[i] > 0) {
      const double g = f.gt_disp0->values[i];
      valid1 = true;
      out1 = is_outlier(std::abs(double(f.pred_disp0->values[i]) - g), g, thresholds_);
      record(metrics_.d1, out1, f.obj_map, i);
    }
    if (d2 && f.gt_disp1->values[i] > 0) {
      const double g = f.gt_disp1->values[i];
      valid2 = true;
      out2 = is_outlier(std::abs(double(f.pred_disp1->values[i]) - g), g, thresholds_);
      record(metrics_.d2, out2, f.obj_map, i);
    }
    if (fl && f.gt_flow->valid[i]) {
      const double gu = f.gt_flow->u[i], gv = f.gt_flow->v[i];
      const double du = double(f.pred_flow->u[i]) - gu, dv = double(f.pred_flow->v[i]) - gv;
      validf = true;
      outf = is_outlier(std::hypot(du, dv), std::hypot(gu, gv), thresholds_);
      record(metrics_.fl, outf, f.obj_map, i);
    }
    if (valid1 && valid2 && validf) record(metrics_.sf, out1 || out2 || outf, f.obj_map, i);
  }
  ++metrics_.images;
}

}  // namespace epc::eval
