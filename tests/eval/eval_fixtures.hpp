#pragma once
// Tiny KITTI-layout ground truth and prediction folders written into a fresh temporary
// directory with the data/kitti_io.hpp writers, for the protocol and command-line tests.
#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <string>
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

}  // namespace epc::eval::test
