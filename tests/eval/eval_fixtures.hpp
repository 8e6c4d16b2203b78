#pragma once
// Tiny KITTI-layout ground truth and prediction folders written into a fresh temporary
// directory with the data/kitti_io.hpp writers, for the protocol and command-line tests.
#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>
#include <unistd.h>

#include "data/kitti_io.hpp"
#include "data/png_codec.hpp"

namespace epc::eval::test {

namespace fs = std::filesystem;

// Removes itself at the end of the test.
struct TempDir {
  fs::path path;
  TempDir() {
    static std::atomic<int> counter{0};
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path = fs::temp_directory_path() / ("epc_eval_" + std::to_string(::getpid()) + "_" +
                                        std::string(info ? info->name() : "x") + "_" + std::to_string(counter++));
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
};

inline void write_text(const fs::path& file, const std::string& text) {
  fs::create_directories(file.parent_path());
  std::ofstream(file) << text;
}

// An 8x6 camera with f = 100 px and baseline b3 - b2 = 0.6 - 0.06 = 0.54 m: f B = 54, so
// disparities 27, 13.5, 54 are depths 2, 4, 1 m, all exact in the 1/256 PNG encodings.
constexpr int kW = 8, kH = 6;
constexpr double kFocalBaseline = 54.0;
inline std::string calib_text() {
  return "S_rect_02: 8 6\nR_rect_00: 1 0 0 0 1 0 0 0 1\n"
         "P_rect_02: 100 0 4 -6 0 100 3 0 0 0 1 0\nP_rect_03: 100 0 4 -60 0 100 3 0 0 0 1 0\n";
}

inline data::ScalarMap disparity_fixture(int frame) {
  data::ScalarMap d{kW, kH, std::vector<float>(size_t(kW) * kH, 27.0f)};
  for (int x = 0; x < kW; ++x) d.values[size_t(x)] = 0;  // top row invalid
  for (int i = 16; i < 24; ++i) d.values[size_t(i)] = frame == 0 ? 13.5f : 54.0f;
  return d;
}
inline data::LabelMap obj_map_fixture() {
  data::LabelMap m{kW, kH, std::vector<uint16_t>(size_t(kW) * kH, 0)};
  for (int i = 16; i < 28; ++i) m.labels[size_t(i)] = 1;  // a "car" on rows 2-3
  return m;
}
inline data::FlowMap flow_fixture() {
  const size_t n = size_t(kW) * kH;
  data::FlowMap f{kW, kH, std::vector<float>(n, 10.0f), std::vector<float>(n, -2.0f), std::vector<uint8_t>(n, 1)};
  f.valid[n - 1] = 0;
  return f;
}

// <root>/training/{disp_occ_0,disp_noc_0,disp_occ_1,flow_occ,obj_map,calib_cam_to_cam} for frames
// 000000 and 000001.
inline void write_kitti2015_gt(const fs::path& root) {
  const fs::path t = root / "training";
  for (const char* kind : {"disp_occ_0", "disp_noc_0", "disp_occ_1", "flow_occ", "obj_map", "calib_cam_to_cam"})
    fs::create_directories(t / kind);
  for (const std::string id : {"000000", "000001"}) {
    data::write_kitti_scalar_png(t / "disp_occ_0" / (id + "_10.png"), disparity_fixture(0));
    data::write_kitti_scalar_png(t / "disp_noc_0" / (id + "_10.png"), disparity_fixture(0));
    data::write_kitti_scalar_png(t / "disp_occ_1" / (id + "_10.png"), disparity_fixture(1));
    data::write_kitti_flow_png(t / "flow_occ" / (id + "_10.png"), flow_fixture());
    data::write_obj_map_png(t / "obj_map" / (id + "_10.png"), obj_map_fixture());
    write_text(t / "calib_cam_to_cam" / (id + ".txt"), calib_text());
  }
}

// Predictions equal to the ground truth: disp, disp_next, flow, depth (f B / d), mask.
inline void write_perfect_predictions(const fs::path& pred) {
  for (const char* kind : {"disp", "disp_next", "flow", "depth", "mask"}) fs::create_directories(pred / kind);
  for (const std::string key : {"000000_10", "000001_10"}) {
    data::write_kitti_scalar_png(pred / "disp" / (key + ".png"), disparity_fixture(0));
    data::write_kitti_scalar_png(pred / "disp_next" / (key + ".png"), disparity_fixture(1));
    data::write_kitti_flow_png(pred / "flow" / (key + ".png"), flow_fixture());
    data::ScalarMap depth = disparity_fixture(0);
    for (float& v : depth.values) v = v > 0 ? float(kFocalBaseline / v) : 1.0f;
    data::write_kitti_scalar_png(pred / "depth" / (key + ".png"), depth);
    std::vector<uint8_t> mask(size_t(kW) * kH, 0);  // 8-bit grey round(255 S)
    const auto obj = obj_map_fixture();
    for (size_t i = 0; i < obj.labels.size(); ++i) mask[i] = obj.labels[i] ? 255 : 0;
    data::png_encode(pred / "mask" / (key + ".png"), kW, kH, 1, 8, mask.data(), nullptr);
  }
}

// A 5x4 frame with sparse predictions (0 = invalid), for the devkit's background interpolation
// (tests/eval/test_background_interpolation.cpp computes its scores by hand). Row 0 is
// foreground in the obj_map. Invalid ground truth: disp_occ_0 at (1, 4) and (3, 4),
// disp_occ_1 at (3, 4), flow_occ at (1, 2), (1, 3), (1, 4); flow predictions are (u, v) with
// "valid" false where the value is {0, 0} in the tables below.
struct SparseCase {
  static constexpr int w = 5, h = 4;
  data::ScalarMap gt_d0, gt_d1, pred_d0, pred_d1;
  data::FlowMap gt_flow, pred_flow;
  data::LabelMap obj_map;
};
inline SparseCase sparse_case() {
  SparseCase c;
  auto scalar = [](std::vector<float> v) { return data::ScalarMap{SparseCase::w, SparseCase::h, std::move(v)}; };
  c.gt_d0 = scalar({20, 20, 20, 20, 30,  //
                    2.5, 2.5, 10, 10, 0,  //
                    10, 12, 40, 40, 40,  //
                    10, 30, 40, 40, 0});
  c.pred_d0 = scalar({0, 20, 0, 0, 30,  //
                      0, 0, 0, 0, 0,     //
                      10, 0, 40, 0, 0,   //
                      0, 0, 0, 0, 0});
  c.gt_d1 = scalar({8, 8, 8, 8, 8,  //
                    8, 8, 8, 8, 8,  //
                    50, 50, 20, 20, 20,  //
                    50, 20, 20, 20, 0});
  c.pred_d1 = scalar({0, 0, 0, 0, 0,  //
                      0, 0, 8, 0, 0,  //
                      50, 0, 0, 0, 20,  //
                      50, 20, 20, 20, 20});
  using UV = std::pair<float, float>;
  auto flow = [](const std::vector<UV>& uv, const std::vector<uint8_t>& valid) {
    data::FlowMap f{SparseCase::w, SparseCase::h, {}, {}, valid};
    for (const auto& [u, v] : uv) {
      f.u.push_back(u);
      f.v.push_back(v);
    }
    return f;
  };
  c.gt_flow = flow({{5, 1}, {1, 1}, {1, 1}, {1, 5}, {1, 5},  //
                    {2, 2}, {10, 0}, {0, 0}, {0, 0}, {0, 0},  //
                    {-4, 2}, {-4, 2}, {-4, 2}, {-4, -3}, {6, -3},  //
                    {-4, 2}, {-4, 2}, {-4, -3}, {-4, -3}, {6, -3}},
                   {1, 1, 1, 1, 1, 1, 1, 0, 0, 0, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1});
  c.pred_flow = flow({{5, 1}, {0, 0}, {0, 0}, {1, 5}, {0, 0},  //
                      {0, 0}, {0, 0}, {0, 0}, {0, 0}, {0, 0},  //
                      {0, 0}, {-4, 2}, {0, 0}, {0, 0}, {6, -3},  //
                      {0, 0}, {0, 0}, {0, 0}, {0, 0}, {0, 0}},
                     {1, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 1, 0, 0, 0, 0, 0});
  c.obj_map = {SparseCase::w, SparseCase::h, std::vector<uint16_t>(size_t(SparseCase::w) * SparseCase::h, 0)};
  for (size_t i = 0; i < size_t(SparseCase::w); ++i) c.obj_map.labels[i] = 1;
  return c;
}
// The sparse case as one KITTI 2015 frame: <root>/gt/training/..., <root>/pred/{disp,disp_next,flow}.
inline void write_sparse_case(const fs::path& root) {
  const SparseCase c = sparse_case();
  const fs::path t = root / "gt" / "training", p = root / "pred";
  for (const fs::path& d : {t / "disp_occ_0", t / "disp_occ_1", t / "flow_occ", t / "obj_map", p / "disp",
                            p / "disp_next", p / "flow"})
    fs::create_directories(d);
  data::write_kitti_scalar_png(t / "disp_occ_0" / "000000_10.png", c.gt_d0);
  data::write_kitti_scalar_png(t / "disp_occ_1" / "000000_10.png", c.gt_d1);
  data::write_kitti_flow_png(t / "flow_occ" / "000000_10.png", c.gt_flow);
  data::write_obj_map_png(t / "obj_map" / "000000_10.png", c.obj_map);
  data::write_kitti_scalar_png(p / "disp" / "000000_10.png", c.pred_d0);
  data::write_kitti_scalar_png(p / "disp_next" / "000000_10.png", c.pred_d1);
  data::write_kitti_flow_png(p / "flow" / "000000_10.png", c.pred_flow);
}

}  // namespace epc::eval::test
