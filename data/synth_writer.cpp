// epc-synth writers: KITTI raw drives and KITTI 2015 training pairs, through the codecs of
// data/kitti_io.hpp. Frames are independent jobs spread over std::threads; every file depends
// only on its own job, so the bytes written do not depend on the thread count or order.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <fstream>
#include <iostream>
#include <mutex>
#include <thread>

#include "data/datasets.hpp"
#include "data/kitti_io.hpp"
#include "data/synth.hpp"
#include "data/synth_random.hpp"
#include "engine/error.hpp"

namespace epc::data::synth {
namespace fs = std::filesystem;

uint64_t sequence_seed(uint64_t seed, int sequence) {
  return splitmix64(splitmix64(seed) ^ (0x5E0ull << 32) ^ uint64_t(sequence));
}
uint64_t pair_seed(uint64_t seed, int pair) { return splitmix64(splitmix64(seed) ^ (0x2015ull << 32) ^ uint64_t(pair)); }

namespace {

std::string sci(double v) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.12e", v == 0.0 ? 0.0 : v);  // no "-0"
  return buf;
}
std::string nums(std::initializer_list<double> v) {
  std::string s;
  for (double x : v) {
    if (!s.empty()) s += ' ';
    s += sci(x);
  }
  return s;
}

void write_text(const fs::path& file, const std::string& text) {
  std::ofstream f(file, std::ios::binary | std::ios::trunc);
  if (!f) throw Error(file.string() + ": cannot open for writing");
  f.write(text.data(), std::streamsize(text.size()));
  f.close();
  if (!f) throw Error(file.string() + ": write error (disk full?)");
}

void make_dirs(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw Error(dir.string() + ": cannot create directory: " + ec.message());
}

std::string frame_name(int i, int digits) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%0*d", digits, i);
  return buf;
}

ImageRGB to_image(const View& v) { return ImageRGB{v.width, v.height, v.rgb}; }

ScalarMap depth_map(const View& v) {
  ScalarMap m{v.width, v.height, std::vector<float>(v.depth.size(), 0.0f)};
  for (size_t i = 0; i < v.depth.size(); ++i) {
    const float d = v.depth[i];
    if (std::isfinite(d) && d > 0 && d < float(kMaxDepthPng)) m.values[i] = d;  // sky and > 255.99 m: 0
  }
  return m;
}
ScalarMap scalar_map(int w, int h, const std::vector<float>& v) { return ScalarMap{w, h, v}; }
// Flow file contents; without sky_flow, pixels with no disparity at t (the sky) are invalid.
FlowMap flow_map(const MotionGT& m, bool noc, bool sky_flow) {
  FlowMap f{m.width, m.height, m.flow_u, m.flow_v, noc ? m.flow_noc : m.flow_occ};
  for (size_t i = 0; i < f.u.size(); ++i) {
    if (!sky_flow && m.disp0_occ[i] <= 0) f.valid[i] = 0;
    if (!f.valid[i]) f.u[i] = f.v[i] = 0.0f;
  }
  return f;
}
LabelMap label_map(const MotionGT& m) { return LabelMap{m.width, m.height, m.obj_map}; }

// ", crossing N" (of the moving cars) where crossing cars were asked for.
std::string crossing_info(const GeneratorOptions& o, const Scene& sc) {
  if (o.crossing <= 0) return "";
  const auto n = std::count_if(sc.objects.begin(), sc.objects.end(), [](const Object& x) { return x.motion == Motion::Crossing; });
  return ", crossing " + std::to_string(n);
}

SceneOptions scene_options(const GeneratorOptions& o, int frames) {
  SceneOptions s;
  s.frames = frames;
  s.moving_objects = o.objects;
  s.crossing_objects = o.crossing;
  s.parked_per_100m = o.parked_per_100m;
  s.static_ahead_prob = o.static_ahead_prob;
  s.ego_speed_min = o.ego_speed_min;
  s.ego_speed_max = o.ego_speed_max;
  return s;
}

// "2000_01_01" -> "2000-01-01"
std::string iso_date(const std::string& date) {
  std::string d = date;
  std::replace(d.begin(), d.end(), '_', '-');
  return d;
}
std::string timestamps(const std::string& date, int frames, double fps) {
  std::string s;
  for (int i = 0; i < frames; ++i) {
    const long long ns = std::llround(i * 1e9 / fps);
    const long long sec = ns / 1000000000LL, rem = ns % 1000000000LL;
    char buf[96];
    std::snprintf(buf, sizeof buf, "%s %02lld:%02lld:%02lld.%09lld\n", iso_date(date).c_str(), sec / 3600 % 24,
                  sec / 60 % 60, sec % 60, rem);
    s += buf;
  }
  return s;
}
std::string cam_txt(const Intrinsics& K) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "%.18e %.18e %.18e\n%.18e %.18e %.18e\n%.18e %.18e %.18e\n", K.fx, 0.0, K.cx, 0.0, K.fy,
                K.cy, 0.0, 0.0, 1.0);
  return buf;
}

}  // namespace

std::string calib_cam_to_cam_text(const Intrinsics& K) {
  // Rectified rig, camera 0 the reference; centres (x, metres) in camera 0's frame.
  const double centre[4] = {0.0, kBaseline, -0.06, kBaseline - 0.06};
  const double W = K.width, H = K.height;
  std::string s;
  s += "calib_time: 01-Jan-2000 00:00:00\n";
  s += "corner_dist: " + sci(0.0995) + "\n";
  for (int c = 0; c < 4; ++c) {
    std::string id = "0";
    id += char('0' + c);
    const double tx = -centre[c];  // x_cam = x_cam0 + T
    s += "S_" + id + ": " + nums({W, H}) + "\n";
    s += "K_" + id + ": " + nums({K.fx, 0, K.cx, 0, K.fy, K.cy, 0, 0, 1}) + "\n";
    s += "D_" + id + ": " + nums({0, 0, 0, 0, 0}) + "\n";
    s += "R_" + id + ": " + nums({1, 0, 0, 0, 1, 0, 0, 0, 1}) + "\n";
    s += "T_" + id + ": " + nums({tx, 0, 0}) + "\n";
    s += "S_rect_" + id + ": " + nums({W, H}) + "\n";
    s += "R_rect_" + id + ": " + nums({1, 0, 0, 0, 1, 0, 0, 0, 1}) + "\n";
    s += "P_rect_" + id + ": " + nums({K.fx, 0, K.cx, K.fx * tx, 0, K.fy, K.cy, 0, 0, 0, 1, 0}) + "\n";
  }
  return s;
}

GeneratorReport generate(const GeneratorOptions& o) {
  if (o.out.empty()) throw Error("epc-synth: no output directory");
  if (o.width < 8 || o.height < 8) throw Error("epc-synth: image size " + std::to_string(o.width) + "x" + std::to_string(o.height) + " is too small (>= 8x8)");
  if (o.sequences < 0 || o.kitti2015_pairs < 0 || o.objects < 0 || o.crossing < 0) throw Error("epc-synth: negative count");
  if (o.sequences > 0 && o.frames < 1) throw Error("epc-synth: --frames must be >= 1");
  if (o.sequences > 9999) throw Error("epc-synth: at most 9999 drives (drive_XXXX)");
  if (!(o.ego_speed_min > 0 && o.ego_speed_max >= o.ego_speed_min)) throw Error("epc-synth: need 0 < ego speed min <= max");
  const auto t_start = std::chrono::steady_clock::now();
  const Intrinsics K = kitti_intrinsics(o.width, o.height);
  RenderOptions ro;
  ro.supersample = o.supersample;
  ro.adaptive = o.adaptive;
  ro.threads = 1;  // parallel over frames instead
  const std::string calib = calib_cam_to_cam_text(K);

  // Drives: scenes and per-drive text files first (serial, cheap).
  const fs::path date_dir = o.out / o.date;
  std::vector<Scene> scenes;
  std::vector<fs::path> drive_dirs;
  std::string split, info;
  info += "epc-synth output\nwidth: " + std::to_string(o.width) + "\nheight: " + std::to_string(o.height) +
          "\nseed: " + std::to_string(o.seed) + "\nsupersample: " + std::to_string(o.supersample) + (o.adaptive ? " (adaptive)" : " (everywhere)") +
          "\nframes_per_drive: " + std::to_string(o.frames) + "\nobjects: " + std::to_string(o.objects) + "\n" +
          (o.crossing > 0 ? "crossing: " + std::to_string(o.crossing) + "\n" : "");
  if (o.sequences > 0) {
    make_dirs(date_dir);
    write_text(date_dir / "calib_cam_to_cam.txt", calib);
  }
  for (int s = 0; s < o.sequences; ++s) {
    scenes.push_back(make_scene(scene_options(o, o.frames), sequence_seed(o.seed, s)));
    const Scene& sc = scenes.back();
    const std::string drive = o.date + "_drive_" + frame_name(s + 1, 4) + "_sync";
    const fs::path d = date_dir / drive;
    drive_dirs.push_back(d);
    for (const char* cam : {"image_02", "image_03"}) {
      make_dirs(d / cam / "data");
      make_dirs(d / "proj_depth" / "groundtruth" / cam);
      write_text(d / cam / "timestamps.txt", timestamps(o.date, o.frames, sc.options.fps));
      write_text(d / cam / "cam.txt", cam_txt(K));
      std::vector<Eigen::Isometry3d> poses;
      for (int f = 0; f < o.frames; ++f) poses.push_back(sc.camera_pose_file(f, cam[7] == '2' ? 2 : 3));
      write_kitti_poses(d / cam / "poses.txt", poses);
    }
    if (o.raw_motion_gt)
      for (const char* sub : {"flow_occ", "flow_noc", "obj_map", "disp_occ_1"}) make_dirs(d / "synth_gt" / sub);
    for (int f = 1; f + 1 < o.frames; ++f)
      for (const char* side : {"l", "r"}) split += o.date + "/" + drive + " " + std::to_string(f) + " " + side + "\n";
    info += "drive " + drive + ": ego_speed " + sci(sc.ego_speed) + " m/s, moving " + std::to_string(sc.moving_count()) +
            ", fig4_car " + (sc.ego_locked_object() >= 0 ? "yes" : "no") + crossing_info(o, sc) + "\n";
  }
  if (o.sequences > 0) write_text(o.out / "train_files.txt", split);

  const fs::path k15 = o.out / "kitti2015" / "training";
  if (o.kitti2015_pairs > 0)
    for (const char* sub : {"image_2", "image_3", "disp_occ_0", "disp_noc_0", "disp_occ_1", "disp_noc_1", "flow_occ",
                            "flow_noc", "obj_map", "calib_cam_to_cam", "poses"})
      make_dirs(k15 / sub);

  // Jobs: every raw frame, then every KITTI 2015 pair.
  const long n_raw = long(o.sequences) * o.frames;
  const long n_jobs = n_raw + o.kitti2015_pairs;
  std::vector<std::exception_ptr> errors(static_cast<size_t>(n_jobs));
  std::vector<std::string> pair_info(static_cast<size_t>(o.kitti2015_pairs));
  std::atomic<long> next{0}, done{0};
  std::mutex log_mutex;

  auto raw_job = [&](long j) {
    const int s = int(j / o.frames), f = int(j % o.frames);
    const Scene& sc = scenes[size_t(s)];
    const fs::path& d = drive_dirs[size_t(s)];
    const std::string name = frame_name(f, 10) + ".png";
    const View left = render_view(sc, K, f, 2, ro);
    const View right = render_view(sc, K, f, 3, ro);
    write_png_rgb(d / "image_02" / "data" / name, to_image(left));
    write_png_rgb(d / "image_03" / "data" / name, to_image(right));
    const std::string drive = d.parent_path().filename().string() + "/" + d.filename().string();
    write_kitti_scalar_png(kitti_raw_depth_path(o.out, drive, f, false, KittiRawDepth::groundtruth), depth_map(left));
    write_kitti_scalar_png(kitti_raw_depth_path(o.out, drive, f, true, KittiRawDepth::groundtruth), depth_map(right));
    if (o.raw_motion_gt && f + 1 < o.frames) {
      const MotionGT m = motion_ground_truth(sc, K, left, f, 1);
      write_kitti_flow_png(d / "synth_gt" / "flow_occ" / name, flow_map(m, false, o.sky_flow));
      write_kitti_flow_png(d / "synth_gt" / "flow_noc" / name, flow_map(m, true, o.sky_flow));
      write_obj_map_png(d / "synth_gt" / "obj_map" / name, label_map(m));
      write_kitti_scalar_png(d / "synth_gt" / "disp_occ_1" / name, scalar_map(m.width, m.height, m.disp1_occ));
    }
  };
  auto pair_job = [&](int p) {
    const Scene sc = make_scene(scene_options(o, 2), pair_seed(o.seed, p));
    const std::string id = frame_name(p, 6);
    const View l0 = render_view(sc, K, 0, 2, ro), l1 = render_view(sc, K, 1, 2, ro);
    const View r0 = render_view(sc, K, 0, 3, ro), r1 = render_view(sc, K, 1, 3, ro);
    const MotionGT m = motion_ground_truth(sc, K, l0, 0, 1);
    write_png_rgb(k15 / "image_2" / (id + "_10.png"), to_image(l0));
    write_png_rgb(k15 / "image_2" / (id + "_11.png"), to_image(l1));
    write_png_rgb(k15 / "image_3" / (id + "_10.png"), to_image(r0));
    write_png_rgb(k15 / "image_3" / (id + "_11.png"), to_image(r1));
    write_kitti_scalar_png(k15 / "disp_occ_0" / (id + "_10.png"), scalar_map(m.width, m.height, m.disp0_occ));
    write_kitti_scalar_png(k15 / "disp_noc_0" / (id + "_10.png"), scalar_map(m.width, m.height, m.disp0_noc));
    write_kitti_scalar_png(k15 / "disp_occ_1" / (id + "_10.png"), scalar_map(m.width, m.height, m.disp1_occ));
    write_kitti_scalar_png(k15 / "disp_noc_1" / (id + "_10.png"), scalar_map(m.width, m.height, m.disp1_noc));
    write_kitti_flow_png(k15 / "flow_occ" / (id + "_10.png"), flow_map(m, false, o.sky_flow));
    write_kitti_flow_png(k15 / "flow_noc" / (id + "_10.png"), flow_map(m, true, o.sky_flow));
    write_obj_map_png(k15 / "obj_map" / (id + "_10.png"), label_map(m));
    write_text(k15 / "calib_cam_to_cam" / (id + ".txt"), calib);
    write_kitti_poses(k15 / "poses" / (id + ".txt"), {sc.camera_pose_file(0), sc.camera_pose_file(1)});
    pair_info[size_t(p)] = "pair " + id + ": moving " + std::to_string(sc.moving_count()) + ", fig4_car " +
                           (sc.ego_locked_object() >= 0 ? "yes" : "no") + crossing_info(o, sc) + "\n";
  };

  const int n_threads = int(std::max<long>(1, std::min<long>(o.threads, n_jobs)));
  auto worker = [&] {
    for (long j; (j = next.fetch_add(1)) < n_jobs;) {
      try {
        if (j < n_raw) raw_job(j);
        else pair_job(int(j - n_raw));
      } catch (...) {
        errors[size_t(j)] = std::current_exception();
        next.store(n_jobs);  // stop early
      }
      const long k = ++done;
      if (o.verbose && (k % 50 == 0 || k == n_jobs)) {
        std::lock_guard<std::mutex> lock(log_mutex);
        std::cerr << "epc-synth: " << k << " / " << n_jobs << " jobs\n";
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < n_threads; ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
  for (const auto& s : pair_info) info += s;
  write_text(o.out / "synth_info.txt", info);

  GeneratorReport r;
  r.raw_frames = n_raw;
  r.kitti2015_pairs = o.kitti2015_pairs;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return r;
}

}  // namespace epc::data::synth
