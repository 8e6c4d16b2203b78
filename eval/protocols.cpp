#include "eval/protocols.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <set>

#include <nlohmann/json.hpp>

#include "data/calibration.hpp"
#include "data/datasets.hpp"
#include "data/file_util.hpp"
#include "data/maps.hpp"
#include "data/png_codec.hpp"
#include "data/velodyne.hpp"
#include "engine/error.hpp"
#include "eval/error_maps.hpp"

namespace epc::eval {

namespace {

using data::is_dir;
using data::is_file;

std::string size_text(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }


std::vector<fs::path> sorted_entries(const fs::path& dir, bool directories) {
  std::vector<fs::path> out;
  for (const auto& e : fs::directory_iterator(dir))
    if (directories ? e.is_directory() : e.is_regular_file()) out.push_back(e.path());
  std::sort(out.begin(), out.end(),
            [](const fs::path& a, const fs::path& b) { return data::natural_less(a.filename().string(), b.filename().string()); });
  return out;
}

// The size check every prediction goes through: equal, or resampled when the user asked.
bool needs_resize(const fs::path& file, int w, int h, const PredictionLoad& to) {
  if (w == to.width && h == to.height) return false;
  if (!to.resize)
    throw Error(file.string() + ": prediction is " + size_text(w, h) + " but the ground truth " + to.gt_file.string() +
                " is " + size_text(to.width, to.height) + " (pass --resize to resample predictions explicitly)");
  return true;
}

void write_error_map(const fs::path& dir, const std::string& sub, const std::string& key, const data::ImageRGB& im) {
  if (dir.empty()) return;
  fs::create_directories(dir / sub);
  data::write_png_rgb(dir / sub / (key + ".png"), im);
}

void require_prediction(const PredictionStore& store, const std::vector<std::string>& kinds, const std::string& key,
                        bool allow_missing, bool& missing) {
  for (const auto& kind : kinds) {
    if (store.has(kind, key)) continue;
    if (!allow_missing)
      throw Error(store.file(kind, key).string() + ": no prediction for ground-truth frame " + key +
                  " (pass --allow-missing to leave such frames out)");
    missing = true;
  }
}

}  // namespace

// ---- Predictions ----

PredictionStore::PredictionStore(fs::path root) : root_(std::move(root)) {
  if (!is_dir(root_)) throw Error(root_.string() + ": prediction folder does not exist");
}
bool PredictionStore::has_kind(const std::string& kind) const { return is_dir(root_ / kind); }
bool PredictionStore::has(const std::string& kind, const std::string& key) const { return is_file(file(kind, key)); }

std::string kitti_raw_key(const std::string& drive, long long frame) {
  const auto slash = drive.find_last_of('/');
  char digits[32];
  std::snprintf(digits, sizeof digits, "%010lld", frame);
  return (slash == std::string::npos ? drive : drive.substr(slash + 1)) + "_" + digits;
}

std::vector<float> resize_bilinear(const std::vector<float>& src, int sw, int sh, int w, int h) {
  data::Map m(sw, sh);
  m.data = src;
  return data::resize_bilinear(m, w, h).data;
}

namespace {

data::ScalarMap load_scalar(const fs::path& file, const PredictionLoad& to, bool disparity) {
  data::ScalarMap m = data::read_kitti_scalar_png(file);
  if (disparity && to.interpolate_background) interpolate_background(m);
  if (!needs_resize(file, m.width, m.height, to)) return m;
  const float s = float(to.width) / float(m.width);
  m.values = resize_bilinear(m.values, m.width, m.height, to.width, to.height);
  if (disparity)
    for (float& v : m.values) v *= s;
  m.width = to.width;
  m.height = to.height;
  return m;
}

}  // namespace

data::ScalarMap load_predicted_depth(const fs::path& file, const PredictionLoad& to) { return load_scalar(file, to, false); }
data::ScalarMap load_predicted_disparity(const fs::path& file, const PredictionLoad& to) {
  return load_scalar(file, to, true);
}
std::vector<float> load_predicted_residual(const fs::path& file, const PredictionLoad& to) {
  return load_scalar(file, to, false).values;
}

data::FlowMap load_predicted_flow(const fs::path& file, const PredictionLoad& to) {
  data::FlowMap f = data::read_kitti_flow_png(file);
  if (to.interpolate_background) interpolate_background(f);
  if (!needs_resize(file, f.width, f.height, to)) return f;
  const float sx = float(to.width) / float(f.width), sy = float(to.height) / float(f.height);
  std::vector<float> valid(f.valid.begin(), f.valid.end());
  f.u = resize_bilinear(f.u, f.width, f.height, to.width, to.height);
  f.v = resize_bilinear(f.v, f.width, f.height, to.width, to.height);
  valid = resize_bilinear(valid, f.width, f.height, to.width, to.height);
  for (float& u : f.u) u *= sx;
  for (float& v : f.v) v *= sy;
  f.valid.resize(valid.size());
  for (size_t i = 0; i < valid.size(); ++i) f.valid[i] = valid[i] > 0.5f ? 1 : 0;
  f.width = to.width;
  f.height = to.height;
  return f;
}

std::vector<float> load_predicted_unit_map(const fs::path& file, const PredictionLoad& to) {
  const data::PngPixels px = data::png_decode(file);
  if (px.channels != 1)
    throw Error(file.string() + ": expected a grey PNG, found " + data::describe_png_layout(px.channels, px.bit_depth));
  std::vector<float> v(size_t(px.width) * size_t(px.height));
  if (px.bit_depth == 8)
    for (size_t i = 0; i < v.size(); ++i) v[i] = float(px.data8[i]) / 255.0f;
  else
    for (size_t i = 0; i < v.size(); ++i) v[i] = float(px.data16[i]) / 65535.0f;
  if (!needs_resize(file, px.width, px.height, to)) return v;
  return resize_bilinear(v, px.width, px.height, to.width, to.height);
}

// ---- KITTI 2015 ----

fs::path kitti2015_training_dir(const fs::path& root) {
  if (is_dir(root / "disp_occ_0") || is_dir(root / "flow_occ") || is_dir(root / "obj_map") || is_dir(root / "disp_occ_1"))
    return root;
  if (is_dir(root / "training")) return root / "training";
  if (is_dir(root / "kitti2015" / "training")) return root / "kitti2015" / "training";  // an epc-synth output
  throw Error(root.string() + ": not a KITTI 2015 ground-truth folder (no disp_occ_0/, flow_occ/ or obj_map/, "
                              "nor training/ holding them)");
}

std::vector<Kitti2015Frame> list_kitti2015(const fs::path& root_in) {
  const fs::path root = kitti2015_training_dir(root_in);
  const std::vector<std::pair<std::string, fs::path Kitti2015Frame::*>> kinds = {
      {"disp_occ_0", &Kitti2015Frame::disp_occ_0}, {"disp_noc_0", &Kitti2015Frame::disp_noc_0},
      {"disp_occ_1", &Kitti2015Frame::disp_occ_1}, {"disp_noc_1", &Kitti2015Frame::disp_noc_1},
      {"flow_occ", &Kitti2015Frame::flow_occ},     {"flow_noc", &Kitti2015Frame::flow_noc},
      {"obj_map", &Kitti2015Frame::obj_map}};
  std::map<std::string, Kitti2015Frame> frames;
  for (const auto& [kind, member] : kinds) {
    if (!is_dir(root / kind)) continue;
    for (const fs::path& f : sorted_entries(root / kind, false)) {
      const std::string stem = f.stem().string();
      if (f.extension() != ".png" || stem.size() < 3 || stem.substr(stem.size() - 3) != "_10") continue;
      Kitti2015Frame& fr = frames[stem];
      fr.key = stem;
      fr.*member = f;
    }
  }
  std::vector<Kitti2015Frame> out;
  for (auto& [key, fr] : frames) {
    const fs::path calib = root / "calib_cam_to_cam" / (key.substr(0, key.size() - 3) + ".txt");
    if (is_file(calib)) fr.calib = calib;
    const fs::path poses = root / "poses" / (key.substr(0, key.size() - 3) + ".txt");
    if (is_file(poses)) fr.poses = poses;
    out.push_back(fr);
  }
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return data::natural_less(a.key, b.key); });
  return out;
}

StereoGeometry stereo_geometry(const fs::path& file, int width, int height) {
  const data::CamToCamCalib c = data::read_calib_cam_to_cam(file);
  const auto s = c.S_rect(2);
  if (s[0] != width || s[1] != height)
    throw Error(file.string() + ": calibration is for " + size_text(s[0], s[1]) + " images (S_rect_02), the ground truth is " +
                size_text(width, height));
  return {c.intrinsics(2).fx, c.stereo_baseline()};
}

std::vector<float> disparity_to_depth(const std::vector<float>& disparity, const StereoGeometry& g) {
  std::vector<float> depth(disparity.size(), 0.0f);
  const double fb = g.focal * g.baseline;
  for (size_t i = 0; i < disparity.size(); ++i)
    if (disparity[i] > 0) depth[i] = float(fb / disparity[i]);
  return depth;
}

// ---- KITTI raw ----

namespace {

RawDepthFrame raw_frame(const fs::path& root, const std::string& drive, long long frame, RawDepthSource source) {
  RawDepthFrame f;
  f.drive = drive;
  f.frame = frame;
  f.key = kitti_raw_key(drive, frame);
  char digits[32];
  std::snprintf(digits, sizeof digits, "%010lld", frame);
  const fs::path drive_dir = root / drive;
  const fs::path scan = drive_dir / "velodyne_points" / "data" / (std::string(digits) + ".bin");
  const fs::path dense = data::kitti_raw_depth_path(root, drive, frame, false, data::KittiRawDepth::groundtruth);
  const std::string date = drive.substr(0, drive.find('/'));
  f.cam_to_cam = root / date / "calib_cam_to_cam.txt";
  f.velo_to_cam = root / date / "calib_velo_to_cam.txt";
  f.velodyne = source == RawDepthSource::velodyne || (source == RawDepthSource::automatic && is_file(scan));
  f.gt_file = f.velodyne ? scan : dense;
  return f;
}

}  // namespace

std::vector<RawDepthFrame> list_raw_depth(const fs::path& root, const fs::path& split_file, RawDepthSource source) {
  if (!is_dir(root)) throw Error(root.string() + ": KITTI raw ground-truth folder does not exist");
  std::vector<RawDepthFrame> out;
  if (!split_file.empty()) {
    for (const auto& item : data::read_kitti_split(split_file)) {
      if (item.right)
        throw Error(split_file.string() + ":" + std::to_string(item.line) +
                    ": right-camera frame; depth ground truth and prediction keys are for the left camera (l)");
      RawDepthFrame f = raw_frame(root, item.drive, item.frame, source);
      if (!is_file(f.gt_file))
        throw Error(f.gt_file.string() + ": ground truth missing for " + split_file.string() + ":" +
                    std::to_string(item.line));
      out.push_back(std::move(f));
    }
    return out;
  }
  for (const std::string& drive : data::list_kitti_raw_drives(root)) {
    for (const fs::path& img : sorted_entries(root / drive / "image_02" / "data", false)) {
      const std::string stem = img.stem().string();
      if (stem.empty() || !std::all_of(stem.begin(), stem.end(), [](unsigned char c) { return std::isdigit(c); }))
        continue;
      RawDepthFrame f = raw_frame(root, drive, std::stoll(stem), source);
      if (is_file(f.gt_file)) out.push_back(std::move(f));
    }
  }
  if (out.empty())
    throw Error(root.string() + ": no depth ground truth found (velodyne_points/data/*.bin or "
                                "proj_depth/groundtruth/image_02/*.png under <date>/<drive>_sync/)");
  return out;
}

data::ScalarMap load_raw_depth_gt(const RawDepthFrame& f) {
  if (!f.velodyne) return data::read_kitti_scalar_png(f.gt_file);
  const auto cam = data::read_calib_cam_to_cam(f.cam_to_cam);
  const auto velo = data::read_calib_rigid(f.velo_to_cam);
  data::VelodyneProjection projection;
  projection.velodyne_depth = true;  // monodepth2 export_gt_depth.py: generate_depth_map(..., 2, True)
  return data::velodyne_depth_map(data::read_velodyne_bin(f.gt_file), cam, velo, 2, projection);
}

MeanDepthBaseline train_mean_of_pngs(const std::vector<fs::path>& files, const DepthEvalOptions& options) {
  MeanDepthBaseline base(options);
  for (const fs::path& f : files) {
    const data::ScalarMap m = data::read_kitti_scalar_png(f);
    base.add_training_gt(m.values.data(), m.values.size());
  }
  return base;
}

// ---- Depth ----

namespace {

// One ground-truth frame of either split, loaded: depth in metres, optional obj_map, and the
// stereo geometry when the prediction is a disparity.
struct DepthFrame {
  std::string key;
  fs::path gt_file;
  data::ScalarMap gt;
  std::optional<data::LabelMap> obj_map;
  fs::path calib;
  // The motion class of every pixel (monocular_ambiguity.hpp) and D' / D where explained, for
  // moving pixels with true flow; empty without flow_occ, poses/ or obj_map.
  std::vector<int8_t> motion_class;  // -1: not a moving pixel with valid flow and depth
  std::vector<float> static_ratio;
};

// Classes the moving pixels of one KITTI 2015-layout frame by the static explanation of their
// true flow under the true camera motion (poses/: camera-to-world at _10 and _11).
void classify_moving_pixels(const Kitti2015Frame& f, DepthFrame& d) {
  if (f.flow_occ.empty() || f.poses.empty() || !d.obj_map || d.calib.empty()) return;
  const data::FlowMap flow = data::read_kitti_flow_png(f.flow_occ);
  if (flow.width != d.gt.width || flow.height != d.gt.height)
    throw Error(f.flow_occ.string() + ": flow is " + size_text(flow.width, flow.height) + ", " + f.disp_occ_0.string() +
                " is " + size_text(d.gt.width, d.gt.height));
  const std::vector<Eigen::Isometry3d> poses = data::read_kitti_poses(f.poses);
  if (poses.size() != 2)
    throw Error(f.poses.string() + ": expected the poses of frames _10 and _11, found " + std::to_string(poses.size()));
  const Eigen::Isometry3d T = poses[1].inverse() * poses[0];  // camera t -> camera t+1
  const Eigen::Matrix3d K = data::read_calib_cam_to_cam(d.calib).K(2);
  const size_t n = d.gt.values.size();
  d.motion_class.assign(n, -1);
  d.static_ratio.assign(n, 0.0f);
  for (int y = 0; y < d.gt.height; ++y)
    for (int x = 0; x < d.gt.width; ++x) {
      const size_t k = size_t(y) * size_t(d.gt.width) + size_t(x);
      const float D = d.gt.values[k];
      if (d.obj_map->labels[k] == 0 || !flow.valid[k] || !(D > 0)) continue;
      const StaticExplanation e = static_explanation(K, T, x, y, flow.u[k], flow.v[k]);
      d.motion_class[k] = int8_t(classify(e, D));
      if (e.explained) d.static_ratio[k] = float(e.depth / D);
    }
}

class DepthFrames {
 public:
  explicit DepthFrames(const DepthProtocolOptions& o) : o_(o) {
    if (o.split == DepthSplit::kitti2015) {
      for (auto& f : list_kitti2015(o.gt))
        if (!f.disp_occ_0.empty()) kitti_.push_back(f);
      if (kitti_.empty())
        throw Error(kitti2015_training_dir(o.gt).string() + "/disp_occ_0: no ground-truth disparities");
    } else {
      raw_ = list_raw_depth(o.gt, o.split_file, o.source);
    }
  }
  size_t size() const { return o_.split == DepthSplit::kitti2015 ? kitti_.size() : raw_.size(); }
  std::string key(size_t i) const { return o_.split == DepthSplit::kitti2015 ? kitti_[i].key : raw_[i].key; }

  DepthFrame load(size_t i) const {
    DepthFrame d;
    d.key = key(i);
    if (o_.split == DepthSplit::kitti2015) {
      const Kitti2015Frame& f = kitti_[i];
      d.gt_file = f.disp_occ_0;
      const data::ScalarMap disp = data::read_kitti_scalar_png(f.disp_occ_0);
      d.calib = !f.calib.empty() ? f.calib : o_.calib;
      if (d.calib.empty())
        throw Error(f.disp_occ_0.string() + ": no calibration to turn disparity into depth (neither " +
                    (kitti2015_training_dir(o_.gt) / "calib_cam_to_cam" / (d.key.substr(0, 6) + ".txt")).string() +
                    " nor --calib)");
      d.gt = disp;
      d.gt.values = disparity_to_depth(disp.values, stereo_geometry(d.calib, disp.width, disp.height));
      if (!f.obj_map.empty()) {
        d.obj_map = data::read_obj_map_png(f.obj_map);
        if (d.obj_map->width != disp.width || d.obj_map->height != disp.height)
          throw Error(f.obj_map.string() + ": obj_map is " + size_text(d.obj_map->width, d.obj_map->height) + ", " +
                      f.disp_occ_0.string() + " is " + size_text(disp.width, disp.height));
      }
      classify_moving_pixels(f, d);
    } else {
      const RawDepthFrame& f = raw_[i];
      d.gt_file = f.gt_file;
      d.gt = load_raw_depth_gt(f);
      d.calib = f.cam_to_cam;
    }
    return d;
  }

 private:
  const DepthProtocolOptions& o_;
  std::vector<Kitti2015Frame> kitti_;
  std::vector<RawDepthFrame> raw_;
};

MeanDepthBaseline train_mean(const DepthProtocolOptions& o) {
  MeanDepthBaseline base(o.metrics);
  if (!o.train_split.empty()) {
    for (const auto& f : list_raw_depth(o.train_gt, o.train_split, o.source)) {
      const data::ScalarMap m = load_raw_depth_gt(f);
      base.add_training_gt(m.values.data(), m.values.size());
    }
  } else {
    if (!is_dir(o.train_gt)) throw Error(o.train_gt.string() + ": training ground-truth folder does not exist");
    std::vector<fs::path> files;
    for (const auto& e : fs::recursive_directory_iterator(o.train_gt))
      if (e.is_regular_file() && e.path().extension() == ".png") files.push_back(e.path());
    std::sort(files.begin(), files.end());
    base = train_mean_of_pngs(files, o.metrics);
  }
  if (base.pixels() == 0) throw Error(o.train_gt.string() + ": no valid training depth found");
  return base;
}

}  // namespace

DepthReport evaluate_depth(const DepthProtocolOptions& o) {
  if (o.pred_kind != "depth" && o.pred_kind != "disp")
    throw Error("depth evaluation: prediction kind '" + o.pred_kind + "' is neither depth nor disp");
  const PredictionStore store(o.pred);
  if (!store.has_kind(o.pred_kind)) throw Error((store.root() / o.pred_kind).string() + ": no such prediction folder");
  const DepthFrames frames(o);

  DepthReport r;
  r.protocol = o.split == DepthSplit::kitti2015 ? "kitti2015" : "eigen";
  r.metrics = o.metrics;
  r.frames = frames.size();

  // Which frames are scored (missing predictions are errors, or left out with allow_missing).
  std::vector<size_t> scored;
  for (size_t i = 0; i < frames.size(); ++i) {
    bool missing = false;
    require_prediction(store, {o.pred_kind}, frames.key(i), o.allow_missing, missing);
    if (missing) r.missing.push_back(frames.key(i));
    else scored.push_back(i);
  }
  if (scored.empty()) throw Error(store.root().string() + ": no prediction for any ground-truth frame");

  // The baseline's constant: the training mean, or the scored frames' own mean depth.
  MeanDepthBaseline base(o.metrics);
  if (!o.train_gt.empty()) {
    base = train_mean(o);
    r.baseline_name = "train mean";
  } else {
    for (size_t i : scored) {
      const auto gt = frames.load(i).gt;
      base.add_training_gt(gt.values.data(), gt.values.size());
    }
    r.baseline_name = "test gt mean";
  }
  r.baseline_depth = base.mean_depth();

  DepthAccumulator all(o.metrics), bg(o.metrics), fg(o.metrics), baseline(o.metrics);
  std::vector<DepthAccumulator> by_class(kMotionClasses, DepthAccumulator(o.metrics));
  std::vector<std::vector<double>> static_ratios(kMotionClasses), pred_ratios(kMotionClasses);
  bool has_classes = false;
  for (size_t i : scored) {
    const DepthFrame f = frames.load(i);
    const PredictionLoad to{f.gt.width, f.gt.height, f.gt_file, o.resize};
    const fs::path pred_file = store.file(o.pred_kind, f.key);
    std::vector<float> pred;
    if (o.pred_kind == "depth") {
      pred = load_predicted_depth(pred_file, to).values;
    } else {
      pred = disparity_to_depth(load_predicted_disparity(pred_file, to).values,
                                stereo_geometry(f.calib, f.gt.width, f.gt.height));
      for (float& v : pred)
        if (v == 0) v = o.metrics.max_depth;  // disparity 0: infinitely far, clamped as monodepth does
    }
    try {
      all.add(pred.data(), f.gt.values.data(), f.gt.width, f.gt.height);
    } catch (const Error& e) {
      throw Error(pred_file.string() + ": " + e.what());
    }
    if (f.obj_map) {
      r.has_regions = true;
      std::vector<uint8_t> is_fg(f.obj_map->labels.size()), is_bg(f.obj_map->labels.size());
      for (size_t k = 0; k < is_fg.size(); ++k) {
        is_fg[k] = f.obj_map->labels[k] > 0 ? 1 : 0;
        is_bg[k] = uint8_t(1 - is_fg[k]);
      }
      bg.add(pred.data(), f.gt.values.data(), f.gt.width, f.gt.height, is_bg.data());
      fg.add(pred.data(), f.gt.values.data(), f.gt.width, f.gt.height, is_fg.data());
    }
    if (!f.motion_class.empty()) {
      has_classes = true;
      const double s = o.metrics.median_scaling && !all.scale_ratios().empty() ? all.scale_ratios().back() : 1.0;
      std::vector<std::vector<uint8_t>> in(kMotionClasses, std::vector<uint8_t>(f.motion_class.size()));
      for (size_t k = 0; k < f.motion_class.size(); ++k) {
        const float g = f.gt.values[k];
        const int c = f.motion_class[k];
        if (c < 0 || !(g > o.metrics.min_depth && g < o.metrics.max_depth)) continue;
        in[size_t(c)][k] = 1;
        if (f.static_ratio[k] > 0) static_ratios[size_t(c)].push_back(f.static_ratio[k]);
        const double p = std::clamp(double(pred[k]) * s, double(o.metrics.min_depth), double(o.metrics.max_depth));
        pred_ratios[size_t(c)].push_back(p / g);
      }
      for (int c = 0; c < kMotionClasses; ++c)
        by_class[size_t(c)].add(pred.data(), f.gt.values.data(), f.gt.width, f.gt.height, in[size_t(c)].data());
    }
    const auto constant = base.prediction(f.gt.width, f.gt.height);
    baseline.add(constant.data(), f.gt.values.data(), f.gt.width, f.gt.height);
    if (!o.error_maps.empty()) {
      // Colour the prediction as scored: scaled by this image's median ratio, clamped.
      const double s = o.metrics.median_scaling && !all.scale_ratios().empty() ? all.scale_ratios().back() : 1.0;
      std::vector<float> scored_pred(pred.size());
      for (size_t k = 0; k < pred.size(); ++k)
        scored_pred[k] = std::clamp(float(pred[k] * s), o.metrics.min_depth, o.metrics.max_depth);
      write_error_map(o.error_maps, "depth", f.key,
                      depth_error_image(scored_pred.data(), f.gt.values.data(), f.gt.width, f.gt.height,
                                        o.metrics.min_depth, o.metrics.max_depth));
    }
  }
  r.all = all.result();
  r.bg = bg.result();
  r.fg = fg.result();
  r.baseline = baseline.result();
  r.scale_ratios = all.scale_ratios();
  if (has_classes)
    for (int c = 0; c < kMotionClasses; ++c) {
      MotionClassRow row;
      row.motion = MotionClass(c);
      row.pixels = pred_ratios[size_t(c)].size();
      if (!static_ratios[size_t(c)].empty()) row.median_static_ratio = median(static_ratios[size_t(c)]);
      if (!pred_ratios[size_t(c)].empty()) row.median_pred_ratio = median(pred_ratios[size_t(c)]);
      row.metrics = by_class[size_t(c)].result();
      r.motion_classes.push_back(row);
    }
  return r;
}

// ---- Scene flow ----

SceneFlowReport evaluate_scene_flow(const SceneFlowProtocolOptions& o) {
  const PredictionStore store(o.pred);
  const auto frames = list_kitti2015(o.gt);
  SceneFlowReport r;
  r.interpolate_background = o.interpolate_background;
  // A measure is evaluated when its prediction folder exists and some frame has its ground truth.
  auto any = [&](fs::path Kitti2015Frame::*m) {
    return std::any_of(frames.begin(), frames.end(), [&](const auto& f) { return !(f.*m).empty(); });
  };
  r.has_d1 = store.has_kind("disp") && any(&Kitti2015Frame::disp_occ_0);
  r.has_d2 = store.has_kind("disp_next") && any(&Kitti2015Frame::disp_occ_1);
  r.has_fl = store.has_kind("flow") && any(&Kitti2015Frame::flow_occ);
  if (!r.has_d1 && !r.has_d2 && !r.has_fl)
    throw Error(store.root().string() + ": nothing to evaluate: needs disp/ with disp_occ_0, disp_next/ with disp_occ_1 "
                                        "or flow/ with flow_occ ground truth under " +
                kitti2015_training_dir(o.gt).string());

  SceneFlowAccumulator acc(o.thresholds);
  for (const auto& f : frames) {
    const bool d1 = r.has_d1 && !f.disp_occ_0.empty(), d2 = r.has_d2 && !f.disp_occ_1.empty(),
               fl = r.has_fl && !f.flow_occ.empty();
    if (!d1 && !d2 && !fl) continue;
    ++r.frames;
    std::vector<std::string> kinds;
    if (d1) kinds.push_back("disp");
    if (d2) kinds.push_back("disp_next");
    if (fl) kinds.push_back("flow");
    bool missing = false;
    require_prediction(store, kinds, f.key, o.allow_missing, missing);
    if (missing) {
      r.missing.push_back(f.key);
      continue;
    }
    std::optional<data::ScalarMap> gt0, gt1, p0, p1;
    std::optional<data::FlowMap> gtf, pf;
    std::optional<data::LabelMap> obj;
    const fs::path& reference = d1 ? f.disp_occ_0 : d2 ? f.disp_occ_1 : f.flow_occ;
    if (d1) gt0 = data::read_kitti_scalar_png(f.disp_occ_0);
    if (d2) gt1 = data::read_kitti_scalar_png(f.disp_occ_1);
    if (fl) gtf = data::read_kitti_flow_png(f.flow_occ);
    const int w = gt0 ? gt0->width : gt1 ? gt1->width : gtf->width;
    const int h = gt0 ? gt0->height : gt1 ? gt1->height : gtf->height;
    auto check_gt = [&](const fs::path& file, int gw, int gh) {
      if (gw != w || gh != h)
        throw Error(file.string() + ": ground truth is " + size_text(gw, gh) + ", " + reference.string() + " is " +
                    size_text(w, h));
    };
    if (gt1) check_gt(f.disp_occ_1, gt1->width, gt1->height);
    if (gtf) check_gt(f.flow_occ, gtf->width, gtf->height);
    if (!f.obj_map.empty()) {
      obj = data::read_obj_map_png(f.obj_map);
      check_gt(f.obj_map, obj->width, obj->height);
      r.has_obj_map = true;
    }
    const bool fill = o.interpolate_background;
    if (d1) p0 = load_predicted_disparity(store.file("disp", f.key), {w, h, f.disp_occ_0, o.resize, fill});
    if (d2) p1 = load_predicted_disparity(store.file("disp_next", f.key), {w, h, f.disp_occ_1, o.resize, fill});
    if (fl) pf = load_predicted_flow(store.file("flow", f.key), {w, h, f.flow_occ, o.resize, fill});
    SceneFlowFrame frame;
    frame.gt_disp0 = gt0 ? &*gt0 : nullptr;
    frame.gt_disp1 = gt1 ? &*gt1 : nullptr;
    frame.gt_flow = gtf ? &*gtf : nullptr;
    frame.obj_map = obj ? &*obj : nullptr;
    frame.pred_disp0 = p0 ? &*p0 : nullptr;
    frame.pred_disp1 = p1 ? &*p1 : nullptr;
    frame.pred_flow = pf ? &*pf : nullptr;
    acc.add(frame);

    if (!o.error_maps.empty()) {
      auto noc_disp = [](const fs::path& p) {
        return is_file(p) ? std::optional(data::read_kitti_scalar_png(p)) : std::nullopt;
      };
      if (d1) {
        const auto noc = noc_disp(f.disp_noc_0);
        write_error_map(o.error_maps, "d1", f.key, disparity_error_image(*p0, *gt0, noc ? &*noc : nullptr));
      }
      if (d2) {
        const auto noc = noc_disp(f.disp_noc_1);
        write_error_map(o.error_maps, "d2", f.key, disparity_error_image(*p1, *gt1, noc ? &*noc : nullptr));
      }
      if (fl) {
        const auto noc = is_file(f.flow_noc) ? std::optional(data::read_kitti_flow_png(f.flow_noc)) : std::nullopt;
        write_error_map(o.error_maps, "fl", f.key, flow_error_image(*pf, *gtf, noc ? &*noc : nullptr));
      }
    }
  }
  if (r.frames == r.missing.size()) throw Error(store.root().string() + ": no prediction for any ground-truth frame");
  r.metrics = acc.result();
  return r;
}

// ---- Segmentation ----

std::vector<uint8_t> baseline_mask(const std::vector<float>& values, MaskRule rule, float threshold,
                                   size_t gmm_fit_samples) {
  if (rule == MaskRule::threshold) return threshold_mask(values, threshold);
  // EM on an evenly strided subset: an image has ~0.5 M pixels and two 1-D modes need far fewer.
  std::vector<float> sample;
  const size_t stride = std::max<size_t>(1, values.size() / std::max<size_t>(1, gmm_fit_samples));
  for (size_t i = 0; i < values.size(); i += stride) sample.push_back(values[i]);
  return gmm_moving_mask(values, fit_two_gaussians(sample));
}

SegReport evaluate_segmentation(const SegProtocolOptions& o) {
  const PredictionStore store(o.pred);
  struct Source {
    std::string kind, name;
  };
  auto rule_name = [](MaskRule rule, float t, const char* unit) {
    if (rule == MaskRule::gmm) return std::string("GMM");
    char buf[64];
    std::snprintf(buf, sizeof buf, "> %g%s", double(t), unit);
    return std::string(buf);
  };
  std::vector<Source> sources;
  if (store.has_kind("mask")) sources.push_back({"mask", "S " + rule_name(MaskRule::threshold, o.mask_threshold, "")});
  if (store.has_kind("rigid_error"))
    sources.push_back({"rigid_error", "rigid photometric error " + rule_name(o.rigid_rule, o.rigid_threshold, "")});
  if (store.has_kind("residual"))
    sources.push_back({"residual", "residual 3D flow |M_d| " + rule_name(o.residual_rule, o.residual_threshold, " m")});
  if (store.has_kind("residual_flow"))
    sources.push_back({"residual_flow", "residual 2D flow |F - F_rigid| " +
                                            rule_name(o.residual_flow_rule, o.residual_flow_threshold, " px")});
  if (sources.empty())
    throw Error(store.root().string() + ": no mask/, rigid_error/, residual/ or residual_flow/ predictions to evaluate");

  SegReport r;
  for (const auto& s : sources) r.rows.push_back({s.name, s.kind, {}, {}});
  std::vector<std::string> kinds;
  for (const auto& s : sources) kinds.push_back(s.kind);
  for (const auto& f : list_kitti2015(o.gt)) {
    if (f.obj_map.empty()) continue;
    ++r.frames;
    bool missing = false;
    require_prediction(store, kinds, f.key, o.allow_missing, missing);
    if (missing) {
      r.missing.push_back(f.key);
      continue;
    }
    const data::LabelMap obj = data::read_obj_map_png(f.obj_map);
    std::vector<uint8_t> moving(obj.labels.size());
    for (size_t i = 0; i < moving.size(); ++i) moving[i] = obj.labels[i] > 0 ? 1 : 0;
    const PredictionLoad to{obj.width, obj.height, f.obj_map, o.resize};
    for (size_t k = 0; k < sources.size(); ++k) {
      const fs::path file = store.file(sources[k].kind, f.key);
      std::vector<uint8_t> mask;
      if (sources[k].kind == "mask") mask = threshold_mask(load_predicted_unit_map(file, to), o.mask_threshold);
      else if (sources[k].kind == "rigid_error")
        mask = baseline_mask(load_predicted_unit_map(file, to), o.rigid_rule, o.rigid_threshold, o.gmm_fit_samples);
      else if (sources[k].kind == "residual")
        mask = baseline_mask(load_predicted_residual(file, to), o.residual_rule, o.residual_threshold, o.gmm_fit_samples);
      else
        mask = baseline_mask(load_predicted_residual(file, to), o.residual_flow_rule, o.residual_flow_threshold,
                             o.gmm_fit_samples);
      r.rows[k].confusion.add(mask.data(), moving.data(), moving.size());
    }
  }
  if (r.frames == 0) throw Error(kitti2015_training_dir(o.gt).string() + "/obj_map: no moving-object ground truth");
  if (r.frames == r.missing.size()) throw Error(store.root().string() + ": no prediction for any ground-truth frame");
  for (auto& row : r.rows) row.metrics = seg_metrics(row.confusion);
  return r;
}

// ---- Pose ----

namespace {

// Frame numbers beyond 10^15 are no frames (and keep n + 1 and the sums below from overflowing).
long long trailing_number(const std::string& key, const fs::path& file) {
  size_t end = key.size(), begin = end;
  while (begin > 0 && std::isdigit(static_cast<unsigned char>(key[begin - 1]))) --begin;
  if (begin == end) throw Error(file.string() + ": frame key '" + printable(key) + "' does not end in a frame number");
  while (begin + 1 < end && key[begin] == '0') ++begin;
  if (end - begin > 15) throw Error(file.string() + ": frame key '" + printable(key) + "' has a frame number beyond 10^15");
  return std::stoll(key.substr(begin));
}

}  // namespace

PoseReport evaluate_pose(const PoseProtocolOptions& o) {
  const PredictionStore store(o.pred);
  const auto gt = data::read_kitti_poses(o.gt_poses);
  const fs::path pred_file = store.root() / "poses.txt";
  if (!is_file(pred_file)) throw Error(pred_file.string() + ": no predicted poses");
  const auto pred = data::read_kitti_poses(pred_file);
  PoseReport r;
  r.frames = pred.size();
  r.snippet_length = o.snippet_length;
  const fs::path summary = store.root() / "summary.json";
  if (is_file(summary)) {
    std::ifstream in(summary);
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(in);
    } catch (const std::exception& e) {
      throw Error(summary.string() + ": not valid JSON: " + printable(e.what()));
    }
    if (!j.contains("frames") || !j["frames"].is_array())
      throw Error(summary.string() + ": no \"frames\" array");
    const auto& list = j["frames"];
    if (list.size() != pred.size())
      throw Error(summary.string() + ": lists " + std::to_string(list.size()) + " frames but " + pred_file.string() +
                  " has " + std::to_string(pred.size()) + " poses");
    std::vector<long long> numbers;
    for (const auto& fr : list) {
      if (!fr.contains("key") || !fr["key"].is_string()) throw Error(summary.string() + ": a frame without \"key\"");
      numbers.push_back(trailing_number(fr["key"].get<std::string>(), summary));
    }
    for (size_t i = 1; i < numbers.size(); ++i)
      if (numbers[i] != numbers[i - 1] + 1)
        throw Error(summary.string() + ": frames " + std::to_string(numbers[i - 1]) + " and " +
                    std::to_string(numbers[i]) + " are not consecutive; snippets need consecutive frames");
    if (!numbers.empty()) r.first_frame = size_t(std::max(0LL, numbers.front()));
    if (numbers.empty() || numbers.front() < 0 || r.first_frame + pred.size() > gt.size())
      throw Error(summary.string() + ": frames " + std::to_string(numbers.empty() ? 0 : numbers.front()) + ".." +
                  std::to_string(numbers.empty() ? 0 : numbers.back()) + " are not all in " + o.gt_poses.string() +
                  " (" + std::to_string(gt.size()) + " poses)");
  } else if (pred.size() != gt.size()) {
    throw Error(pred_file.string() + ": " + std::to_string(pred.size()) + " poses, " + o.gt_poses.string() + " has " +
                std::to_string(gt.size()) + " (add summary.json naming the frames to evaluate a part)");
  }
  const auto first = static_cast<std::ptrdiff_t>(r.first_frame);
  const std::vector<Eigen::Isometry3d> gt_part(gt.begin() + first,
                                               gt.begin() + first + static_cast<std::ptrdiff_t>(pred.size()));
  try {
    r.ate = trajectory_ate(gt_part, pred, o.snippet_length);
  } catch (const Error& e) {  // too few poses for one snippet: the predictions' fault
    throw Error(pred_file.string() + ": " + e.what());
  }
  return r;
}

}  // namespace epc::eval
