// epc-synth files: the KITTI raw and KITTI 2015 layouts, the calibration's key layout (that of
// the real calib_cam_to_cam.txt in ../shared/data) and its geometry, ground truth read back
// from the files consistent with depth + poses, and determinism by seed (byte-identical files
// for any thread count).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include "data/calibration.hpp"
#include "data/kitti_io.hpp"
#include "engine/error.hpp"
#include "tests/data/test_synth_util.hpp"

namespace epc::data::synth::test {
namespace {

fs::path shared_data() {
#ifdef EPC_SHARED_DATA_DIR
  return fs::path(EPC_SHARED_DATA_DIR);
#else
  return fs::path(__FILE__).parent_path() / ".." / ".." / ".." / "shared" / "data";
#endif
}

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// "key: v0 v1 ..." lines -> (key, number of values), in file order.
std::vector<std::pair<std::string, int>> key_layout(const std::string& text) {
  std::vector<std::pair<std::string, int>> out;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    const auto colon = line.find(':');
    if (colon == std::string::npos) continue;
    std::istringstream vals(line.substr(colon + 1));
    int n = 0;
    for (std::string tok; vals >> tok;) ++n;
    out.emplace_back(line.substr(0, colon), n);
  }
  return out;
}

std::map<std::string, std::string> tree(const fs::path& root) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(root))
    if (e.is_regular_file()) files[fs::relative(e.path(), root).generic_string()] = slurp(e.path());
  return files;
}

GeneratorOptions small(const fs::path& out, int threads) {
  GeneratorOptions o;
  o.out = out;
  o.width = 208;
  o.height = 64;
  o.sequences = 2;
  o.frames = 4;
  o.kitti2015_pairs = 2;
  o.objects = 3;
  o.threads = threads;
  o.seed = 5;
  o.raw_motion_gt = true;
  return o;
}

TEST(SynthFiles, CalibrationHasTheKittiKeyLayout) {
  const fs::path ref = shared_data() / "kitti_raw_tiny" / "2011_09_26" / "calib_cam_to_cam.txt";
  if (!fs::exists(ref)) GTEST_SKIP() << ref << " not found";
  const auto want = key_layout(slurp(ref)), got = key_layout(calib_cam_to_cam_text(kitti_intrinsics(416, 128)));
  ASSERT_EQ(got.size(), want.size());
  for (size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(got[i].first, want[i].first) << "line " << i + 1;
    if (want[i].first != "calib_time") {
      EXPECT_EQ(got[i].second, want[i].second) << want[i].first;
    }
  }
}

TEST(SynthFiles, CalibrationGivesTheIntrinsicsAndTheBaseline) {
  TempDir dir;
  const Intrinsics K = kitti_intrinsics(416, 128);
  const fs::path file = dir.path() / "calib_cam_to_cam.txt";
  std::ofstream(file) << calib_cam_to_cam_text(K);
  const CamToCamCalib c = read_calib_cam_to_cam(file);
  for (int cam : {0, 1, 2, 3}) {
    const auto k = c.intrinsics(cam);
    EXPECT_NEAR(k.fx, K.fx, 1e-9);
    EXPECT_NEAR(k.fy, K.fy, 1e-9);
    EXPECT_NEAR(k.cx, K.cx, 1e-9);
    EXPECT_NEAR(k.cy, K.cy, 1e-9);
    EXPECT_EQ(c.S_rect(cam)[0], 416);
    EXPECT_EQ(c.S_rect(cam)[1], 128);
  }
  EXPECT_NEAR(c.stereo_baseline(), kBaseline, 1e-9);
  EXPECT_NEAR(c.camera_centre_x(2), -0.06, 1e-9);  // like KITTI: camera 2 about 6 cm left of camera 0
  EXPECT_NEAR(c.camera_centre_x(3) - c.camera_centre_x(2), 0.54, 1e-9);
}

TEST(SynthFiles, WritesTheKittiRawAndKitti2015Layouts) {
  TempDir dir;
  const GeneratorOptions o = small(dir.path(), 2);
  const GeneratorReport r = generate(o);
  EXPECT_EQ(r.raw_frames, 8);
  EXPECT_EQ(r.kitti2015_pairs, 2);
  const fs::path date = dir.path() / "2000_01_01";
  const fs::path drive = date / "2000_01_01_drive_0002_sync";
  EXPECT_TRUE(fs::exists(date / "calib_cam_to_cam.txt"));
  for (const char* cam : {"image_02", "image_03"}) {
    for (int f = 0; f < 4; ++f) {
      char name[32];
      std::snprintf(name, sizeof name, "%010d.png", f);
      const ImageRGB img = read_png_rgb(drive / cam / "data" / name);
      EXPECT_EQ(img.width, 208);
      EXPECT_EQ(img.height, 64);
      const ScalarMap d = read_kitti_scalar_png(drive / "proj_depth" / "groundtruth" / cam / name);
      EXPECT_EQ(d.width, 208);
    }
    const auto poses = read_kitti_poses(drive / cam / "poses.txt");
    ASSERT_EQ(poses.size(), 4u);
    EXPECT_EQ(poses[0].matrix(), Eigen::Matrix4d::Identity());
    EXPECT_GT(poses[3].translation().z(), 0.9);  // drives forward (z), at least 3 m/s over 0.3 s
    EXPECT_EQ(key_layout(slurp(drive / cam / "timestamps.txt")).size(), 4u);
    EXPECT_TRUE(fs::exists(drive / cam / "cam.txt"));
  }
  for (const char* sub : {"flow_occ", "flow_noc", "obj_map", "disp_occ_1"})
    EXPECT_TRUE(fs::exists(drive / "synth_gt" / sub / "0000000002.png")) << sub;
  EXPECT_FALSE(fs::exists(drive / "synth_gt" / "flow_occ" / "0000000003.png"));  // no t+1 for the last frame
  // Split: frames with both neighbours, left and right.
  const std::string split = slurp(dir.path() / "train_files.txt");
  EXPECT_NE(split.find("2000_01_01/2000_01_01_drive_0001_sync 1 l\n"), std::string::npos);
  EXPECT_NE(split.find("2000_01_01/2000_01_01_drive_0002_sync 2 r\n"), std::string::npos);
  EXPECT_EQ(std::count(split.begin(), split.end(), '\n'), 8);

  const fs::path k15 = dir.path() / "kitti2015" / "training";
  for (const char* id : {"000000", "000001"}) {
    const std::string p10 = std::string(id) + "_10.png", p11 = std::string(id) + "_11.png";
    for (const char* sub : {"image_2", "image_3"}) {
      EXPECT_EQ(read_png_rgb(k15 / sub / p10).width, 208);
      EXPECT_EQ(read_png_rgb(k15 / sub / p11).height, 64);
    }
    for (const char* sub : {"disp_occ_0", "disp_noc_0", "disp_occ_1", "disp_noc_1"})
      EXPECT_EQ(read_kitti_scalar_png(k15 / sub / p10).height, 64) << sub;
    const FlowMap occ = read_kitti_flow_png(k15 / "flow_occ" / p10), noc = read_kitti_flow_png(k15 / "flow_noc" / p10);
    long n_occ = 0, n_noc = 0;
    for (size_t i = 0; i < occ.valid.size(); ++i) {
      n_occ += occ.valid[i];
      n_noc += noc.valid[i];
      if (noc.valid[i]) {
        EXPECT_TRUE(occ.valid[i]);
      }
    }
    EXPECT_GT(n_noc, long(occ.valid.size()) / 2);
    EXPECT_GT(n_occ, n_noc);
    EXPECT_EQ(read_obj_map_png(k15 / "obj_map" / p10).width, 208);
    EXPECT_EQ(read_kitti_poses(k15 / "poses" / (std::string(id) + ".txt")).size(), 2u);
    EXPECT_EQ(slurp(k15 / "calib_cam_to_cam" / (std::string(id) + ".txt")), slurp(date / "calib_cam_to_cam.txt"));
  }
}

// End to end through the files: depth (raw: proj_depth PNG; 2015: f B / disp_occ_0), poses.txt,
// the calibration and the flow PNG agree on every static pixel. Tolerance 0.03 px: the flow PNG
// holds 1/64 px, depth 1/256 m, disparity 1/256 px.
TEST(SynthFiles, FlowFilesMatchDepthPosesAndCalibration) {
  TempDir dir;
  const GeneratorOptions o = small(dir.path(), 2);
  generate(o);
  const fs::path date = dir.path() / "2000_01_01";
  const CamToCamCalib calib = read_calib_cam_to_cam(date / "calib_cam_to_cam.txt");
  const auto ki = calib.intrinsics(2);
  const Intrinsics K{o.width, o.height, ki.fx, ki.fy, ki.cx, ki.cy};
  const double fB = ki.fx * calib.stereo_baseline();
  auto check = [&](const ScalarMap& depth, const FlowMap& flow, const LabelMap& obj, const Eigen::Isometry3d& a,
                   const Eigen::Isometry3d& b, const std::string& what) {
    const Eigen::Isometry3d rel = b.inverse() * a;
    long n = 0;
    double worst = 0;
    for (size_t i = 0; i < depth.values.size(); ++i) {
      if (depth.values[i] <= 0 || !flow.valid[i] || obj.labels[i] != 0) continue;
      const double x = double(i % K.width), y = double(i / K.width);
      double u, v;
      project(K, rel * backproject(K, x, y, depth.values[i]), u, v);
      worst = std::max({worst, std::abs(u - x - flow.u[i]), std::abs(v - y - flow.v[i])});
      ++n;
    }
    EXPECT_GT(n, long(depth.values.size()) / 3) << what;
    EXPECT_LT(worst, 0.03) << what;
  };
  const fs::path drive = date / "2000_01_01_drive_0001_sync";
  const auto poses = read_kitti_poses(drive / "image_02" / "poses.txt");
  for (int f = 0; f < 3; ++f) {
    char name[32];
    std::snprintf(name, sizeof name, "%010d.png", f);
    check(read_kitti_scalar_png(drive / "proj_depth" / "groundtruth" / "image_02" / name),
          read_kitti_flow_png(drive / "synth_gt" / "flow_occ" / name), read_obj_map_png(drive / "synth_gt" / "obj_map" / name),
          poses[f], poses[f + 1], std::string("raw frame ") + name);
  }
  const fs::path k15 = dir.path() / "kitti2015" / "training";
  for (const char* id : {"000000", "000001"}) {
    const std::string p10 = std::string(id) + "_10.png";
    ScalarMap depth = read_kitti_scalar_png(k15 / "disp_occ_0" / p10);
    for (float& d : depth.values) d = d > 0 ? float(fB / d) : 0.0f;
    const auto pp = read_kitti_poses(k15 / "poses" / (std::string(id) + ".txt"));
    check(depth, read_kitti_flow_png(k15 / "flow_occ" / p10), read_obj_map_png(k15 / "obj_map" / p10), pp[0], pp[1],
          std::string("kitti2015 ") + id);
  }
}

TEST(SynthFiles, SameArgumentsGiveByteIdenticalFiles) {
  TempDir a, b, c;
  generate(small(a.path(), 1));
  generate(small(b.path(), 2));  // another thread count: same bytes
  const auto ta = tree(a.path()), tb = tree(b.path());
  ASSERT_GT(ta.size(), 60u);
  ASSERT_EQ(ta.size(), tb.size());
  for (const auto& [name, bytes] : ta) {
    ASSERT_TRUE(tb.count(name)) << name;
    EXPECT_TRUE(tb.at(name) == bytes) << name << " differs";
  }
  GeneratorOptions other = small(c.path(), 2);
  other.seed = 6;
  generate(other);
  const auto tc = tree(c.path());
  const std::string img = "2000_01_01/2000_01_01_drive_0001_sync/image_02/data/0000000000.png";
  ASSERT_TRUE(tc.count(img));
  EXPECT_NE(tc.at(img), ta.at(img)) << "another seed, another scene";
}

TEST(SynthFiles, RejectsBadOptions) {
  TempDir dir;
  GeneratorOptions o = small(dir.path(), 1);
  o.width = 4;
  EXPECT_THROW(generate(o), epc::Error);
  o = small(dir.path(), 1);
  o.ego_speed_min = 0;
  EXPECT_THROW(generate(o), epc::Error);
  o = small(dir.path(), 1);
  o.crossing = -1;
  EXPECT_THROW(generate(o), epc::Error);
  o = small(fs::path(), 1);
  EXPECT_THROW(generate(o), epc::Error);
}

}  // namespace
}  // namespace epc::data::synth::test
