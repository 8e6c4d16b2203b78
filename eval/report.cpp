#include "eval/report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

namespace epc::eval {

namespace {

std::string format(const char* fmt, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, fmt, v);
  return buf;
}

// A plain text table: first column left-aligned, the others right-aligned, a rule under the
// header.
std::string render(const std::vector<std::vector<std::string>>& rows) {
  std::vector<size_t> width;
  for (const auto& row : rows)
    for (size_t c = 0; c < row.size(); ++c) {
      if (width.size() <= c) width.push_back(0);
      width[c] = std::max(width[c], row[c].size());
    }
  std::string out;
  for (size_t r = 0; r < rows.size(); ++r) {
    for (size_t c = 0; c < rows[r].size(); ++c) {
      const std::string& cell = rows[r][c];
      const std::string pad(width[c] - cell.size(), ' ');
      out += c == 0 ? cell + pad : "  " + pad + cell;
    }
    out += "\n";
    if (r == 0) {
      size_t total = 0;
      for (size_t c = 0; c < width.size(); ++c) total += width[c] + (c ? 2 : 0);
      out += std::string(total, '-') + "\n";
    }
  }
  return out;
}

std::vector<std::string> depth_row(const std::string& name, const DepthMetrics& m) {
  if (m.images == 0) return {name, "n/a", "n/a", "n/a", "n/a", "n/a", "n/a", "n/a", "0"};
  return {name,
          format("%.3f", m.abs_rel),
          format("%.3f", m.sq_rel),
          format("%.3f", m.rmse),
          format("%.3f", m.rmse_log),
          format("%.3f", m.a1),
          format("%.3f", m.a2),
          format("%.3f", m.a3),
          std::to_string(m.images)};
}

std::string percent(const OutlierRate& r) { return r.pixels ? format("%.2f", 100.0 * r.rate()) : "n/a"; }

nlohmann::json to_json(const OutlierRate& r) {
  nlohmann::json j = {{"outliers", r.outliers}, {"pixels", r.pixels}};
  j["rate"] = r.pixels ? nlohmann::json(r.rate()) : nlohmann::json(nullptr);
  return j;
}
nlohmann::json to_json(const RegionRates& r) {
  return {{"bg", to_json(r.bg)}, {"fg", to_json(r.fg)}, {"all", to_json(r.all)}};
}

}  // namespace

std::string depth_table(const DepthReport& r, const std::string& method) {
  std::string head = "Depth, " + r.protocol + " split: " + std::to_string(r.all.images) + " of " +
                     std::to_string(r.frames) + " frames, depth capped to " + format("%g", r.metrics.min_depth) + ".." +
                     format("%g", r.metrics.max_depth) + " m" + (r.metrics.garg_crop ? ", Garg crop" : "") +
                     (r.metrics.median_scaling ? ", median scaling" : ", no scaling") + "\n";
  if (!r.missing.empty()) head += std::to_string(r.missing.size()) + " frames without prediction left out\n";
  std::vector<std::vector<std::string>> rows = {
      {"Method", "Abs Rel", "Sq Rel", "RMSE", "RMSE log", "d<1.25", "d<1.25^2", "d<1.25^3", "images"}};
  rows.push_back(depth_row(r.baseline_name + " (" + format("%.2f", r.baseline_depth) + " m)", r.baseline));
  rows.push_back(depth_row(method, r.all));
  if (r.has_regions) {
    rows.push_back(depth_row(method + " bg", r.bg));
    rows.push_back(depth_row(method + " fg", r.fg));
  }
  std::string tail = "(errors: lower is better; d < 1.25^k accuracies: higher is better)\n";
  if (!r.scale_ratios.empty()) {
    std::vector<double> ratios = r.scale_ratios;
    const double med = median(ratios);
    double mean = 0, var = 0;
    for (double v : r.scale_ratios) mean += v;
    mean /= double(r.scale_ratios.size());
    for (double v : r.scale_ratios) var += (v / mean - 1) * (v / mean - 1);
    tail += "scale ratios: median " + format("%.3f", med) + ", std " +
            format("%.3f", std::sqrt(var / double(r.scale_ratios.size()))) + " (relative to the mean)\n";
  }
  std::string classes;
  if (!r.motion_classes.empty()) {
    // The monocular ambiguity of the moving pixels (eval/monocular_ambiguity.hpp).
    size_t total = 0;
    for (const auto& c : r.motion_classes) total += c.pixels;
    std::vector<std::vector<std::string>> crows = {
        {"Moving pixels by D'", "pixels", "share", "D'/D", "Abs Rel", "pred/D", "images"}};
    for (const auto& c : r.motion_classes)
      crows.push_back({motion_class_name(c.motion), std::to_string(c.pixels),
                       total ? format("%.3f", double(c.pixels) / double(total)) : "n/a",
                       c.median_static_ratio > 0 ? format("%.3f", c.median_static_ratio) : "-",
                       c.metrics.images ? format("%.3f", c.metrics.abs_rel) : "n/a",
                       c.pixels ? format("%.3f", c.median_pred_ratio) : "n/a", std::to_string(c.metrics.images)});
    classes = "\n" + method + ": moving pixels by D', the depth at which a static point gives their true flow under the "
              "true camera motion (within 0.5 px; monocular ambiguity, EPC sec. 3.3); D'/D and pred/D are medians\n" +
              render(crows);
  }
  return head + render(rows) + tail + classes;
}

std::string scene_flow_table(const SceneFlowReport& r, const std::string& method) {
  const auto& m = r.metrics;
  std::string head = "Scene flow, KITTI 2015: " + std::to_string(r.frames - r.missing.size()) + " of " +
                     std::to_string(r.frames) + " frames; outliers (%): > 3 px and > 5 %, over all pixels; " +
                     (r.interpolate_background ? "invalid predicted pixels filled by background interpolation (KITTI devkit)"
                                               : "invalid predicted pixels scored as stored (0), not interpolated") +
                     "\n";
  std::vector<std::vector<std::string>> rows = {{"Method", "D1-bg", "D1-fg", "D1-all", "D2-bg", "D2-fg", "D2-all",
                                                 "FL-bg", "FL-fg", "FL-all", "SF-bg", "SF-fg", "SF-all"}};
  rows.push_back({method, percent(m.d1.bg), percent(m.d1.fg), percent(m.d1.all), percent(m.d2.bg), percent(m.d2.fg),
                  percent(m.d2.all), percent(m.fl.bg), percent(m.fl.fg), percent(m.fl.all), percent(m.sf.bg),
                  percent(m.sf.fg), percent(m.sf.all)});
  std::string tail = "(lower is better; n/a: no prediction or ground truth for that measure";
  tail += r.has_obj_map ? ")\n" : "; bg / fg need obj_map)\n";
  return head + render(rows) + tail;
}

std::string seg_table(const SegReport& r) {
  std::string head = "Moving-object segmentation vs obj_map > 0: " + std::to_string(r.frames - r.missing.size()) +
                     " of " + std::to_string(r.frames) + " frames\n";
  std::vector<std::vector<std::string>> rows = {{"Method", "pixel acc.", "mean acc.", "mean IoU", "f.w. IoU"}};
  for (const auto& row : r.rows)
    rows.push_back({row.name, format("%.3f", row.metrics.pixel_acc), format("%.3f", row.metrics.mean_acc),
                    format("%.3f", row.metrics.mean_iou), format("%.3f", row.metrics.fw_iou)});
  return head + render(rows) + "(higher is better)\n";
}

std::string pose_table(const PoseReport& r, const std::string& method) {
  std::string head = "Pose: ATE over " + std::to_string(r.ate.snippets) + " snippets of " +
                     std::to_string(r.snippet_length) + " frames (SfMLearner), frames " +
                     std::to_string(r.first_frame) + ".." + std::to_string(r.first_frame + r.frames - 1) + "\n";
  std::vector<std::vector<std::string>> rows = {{"Method", "ATE (m)", "std"}};
  rows.push_back({method, format("%.4f", r.ate.mean), format("%.4f", r.ate.stddev)});
  return head + render(rows);
}

nlohmann::json to_json(const DepthMetrics& m) {
  return {{"abs_rel", m.abs_rel}, {"sq_rel", m.sq_rel}, {"rmse", m.rmse}, {"rmse_log", m.rmse_log},
          {"a1", m.a1},           {"a2", m.a2},         {"a3", m.a3},     {"images", m.images},
          {"pixels", m.pixels}};
}

nlohmann::json to_json(const DepthReport& r) {
  nlohmann::json j = {{"protocol", r.protocol},
                      {"min_depth", r.metrics.min_depth},
                      {"max_depth", r.metrics.max_depth},
                      {"median_scaling", r.metrics.median_scaling},
                      {"garg_crop", r.metrics.garg_crop},
                      {"frames", r.frames},
                      {"missing", r.missing},
                      {"all", to_json(r.all)},
                      {"baseline", {{"name", r.baseline_name}, {"depth", r.baseline_depth}, {"metrics", to_json(r.baseline)}}}};
  if (r.has_regions) {
    j["bg"] = to_json(r.bg);
    j["fg"] = to_json(r.fg);
  }
  if (!r.scale_ratios.empty()) j["scale_ratios"] = r.scale_ratios;
  if (!r.motion_classes.empty()) {
    nlohmann::json classes = nlohmann::json::array();
    for (const auto& c : r.motion_classes)
      classes.push_back({{"class", motion_class_name(c.motion)},
                         {"pixels", c.pixels},
                         {"median_static_ratio", c.median_static_ratio > 0 ? nlohmann::json(c.median_static_ratio)
                                                                          : nlohmann::json(nullptr)},
                         {"median_pred_ratio", c.median_pred_ratio},
                         {"metrics", to_json(c.metrics)}});
    j["moving_by_static_depth"] = classes;
  }
  return j;
}

nlohmann::json to_json(const SceneFlowReport& r) {
  nlohmann::json j = {{"frames", r.frames}, {"missing", r.missing}, {"images", r.metrics.images},
                      {"has_obj_map", r.has_obj_map}, {"interpolate_background", r.interpolate_background}};
  if (r.has_d1) j["d1"] = to_json(r.metrics.d1);
  if (r.has_d2) j["d2"] = to_json(r.metrics.d2);
  if (r.has_fl) j["fl"] = to_json(r.metrics.fl);
  if (r.has_d1 && r.has_d2 && r.has_fl) j["sf"] = to_json(r.metrics.sf);
  return j;
}

nlohmann::json to_json(const SegReport& r) {
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& row : r.rows)
    rows.push_back({{"name", row.name},
                    {"source", row.source},
                    {"pixel_acc", row.metrics.pixel_acc},
                    {"mean_acc", row.metrics.mean_acc},
                    {"mean_iou", row.metrics.mean_iou},
                    {"fw_iou", row.metrics.fw_iou},
                    {"pixels", row.metrics.pixels},
                    {"confusion", {{row.confusion.count(0, 0), row.confusion.count(0, 1)},
                                   {row.confusion.count(1, 0), row.confusion.count(1, 1)}}}});
  return {{"frames", r.frames}, {"missing", r.missing}, {"rows", rows}};
}

nlohmann::json to_json(const PoseReport& r) {
  return {{"ate_mean", r.ate.mean}, {"ate_std", r.ate.stddev}, {"snippets", r.ate.snippets},
          {"frames", r.frames},     {"first_frame", r.first_frame}, {"snippet_length", r.snippet_length}, {"per_snippet", r.ate.per_snippet}};
}

}  // namespace epc::eval
