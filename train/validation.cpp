#include "train/validation.hpp"

#include <algorithm>
#include <cstdio>
#include <optional>
#include <set>

#include "data/image_ops.hpp"
#include "data/maps.hpp"
#include "engine/error.hpp"
#include "engine/ops/concat.hpp"
#include "eval/protocols.hpp"
#include "train/summary.hpp"

namespace epc::train {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

json metrics_json(const eval::DepthMetrics& m) {
  return {{"abs_rel", m.abs_rel}, {"sq_rel", m.sq_rel}, {"rmse", m.rmse}, {"rmse_log", m.rmse_log},
          {"a1", m.a1},           {"a2", m.a2},         {"a3", m.a3},     {"images", m.images}};
}

fs::path gt_depth_path(const data::KittiRawDataset& ds, const fs::path& root, size_t index) {
  const auto& item = ds.item(index);
  return data::kitti_raw_depth_path(root, item.drive, item.frame, item.right, data::KittiRawDepth::groundtruth);
}

// The ground-truth moving objects of a raw frame that epc-synth --raw-motion-gt writes (left camera
// only, docs/synth.md): <root>/<drive>/synth_gt/obj_map/<frame:010>.png.
fs::path synth_obj_map_path(const fs::path& root, const std::string& drive, long long frame) {
  char name[32];
  std::snprintf(name, sizeof name, "%010lld.png", frame);
  return root / drive / "synth_gt" / "obj_map" / name;
}

}  // namespace

TrainData open_train_data(const TrainConfig& c, const fs::path& root) {
  if (!fs::is_directory(root)) throw Error("training data folder " + root.string() + " does not exist");
  const std::vector<std::string> drives = data::list_kitti_raw_drives(root);
  if (drives.empty()) throw Error("no KITTI raw drives (<date>/<date>_drive_NNNN_sync) under " + root.string());
  const std::set<std::string> held_out(c.data.val_drives.begin(), c.data.val_drives.end());
  for (const std::string& d : held_out)
    if (std::find(drives.begin(), drives.end(), d) == drives.end())
      throw Error("data.val_drives: drive '" + d + "' is not under " + root.string());
  data::KittiRawOptions o;
  o.root = root;
  o.stereo = true;
  if (!c.data.split.empty()) {
    o.split_file = root / c.data.split;
  } else {
    for (const std::string& d : drives)
      if (!held_out.count(d)) o.drives.push_back(d);
    if (o.drives.empty()) throw Error("every drive under " + root.string() + " is held out for validation");
  }
  TrainData td;
  td.root = root;
  td.train = std::make_shared<data::KittiRawDataset>(o);
  if (td.train->size() == 0) throw Error("no training samples under " + root.string());
  if (!held_out.empty()) {
    data::KittiRawOptions v;
    v.root = root;
    v.drives = c.data.val_drives;
    v.source_offsets = {};
    v.stereo = false;
    td.val = std::make_shared<data::KittiRawDataset>(v);
  }
  return td;
}

Validator::Validator(Context& ctx, nets::Model& model, const TrainConfig& c, const TrainData& data) : config_(c) {
  if (!data.val || data.val->size() == 0) return;
  const size_t n = data.val->size(), k = std::min<size_t>(n, size_t(std::max(1, c.data.val_frames)));
  for (size_t i = 0; i < k; ++i) {
    const size_t index = (i * n) / k + n / (2 * k);
    const fs::path gt = gt_depth_path(*data.val, data.root, index);
    if (!fs::exists(gt)) continue;
    const data::Sample s = data.val->load(index);
    frames_.push_back({data::resize_to_planar(s.target, int(c.model.width), int(c.model.height)),
                       data::read_kitti_scalar_png(gt)});
  }
  if (frames_.empty()) return;
  // Train-mean baseline from the ground truth of up to 64 training frames, where present.
  std::vector<fs::path> train_gt;
  const size_t tn = data.train->size(), tk = std::min<size_t>(tn, 64);
  for (size_t i = 0; i < tk; ++i) {
    const fs::path gt = gt_depth_path(*data.train, data.root, (i * tn) / tk);
    if (fs::exists(gt)) train_gt.push_back(gt);
  }
  const eval::MeanDepthBaseline mean_depth = eval::train_mean_of_pngs(train_gt, options());
  if (mean_depth.pixels() > 0) {
    eval::DepthAccumulator acc(options());
    for (const Frame& f : frames_) {
      const auto p = mean_depth.prediction(f.gt.width, f.gt.height);
      acc.add(p.data(), f.gt.values.data(), f.gt.width, f.gt.height);
    }
    baseline_ = metrics_json(acc.result());
    baseline_["mean_depth"] = mean_depth.mean_depth();
  }
  // The summary's consecutive frames: the middle sample of the held-out drives, and the target's
  // obj_map where the synthetic data has one.
  data::KittiRawOptions o;
  o.root = data.root;
  o.drives = c.data.val_drives;
  o.stereo = false;
  const data::KittiRawDataset triples(o);
  if (triples.size() > 0 && c.schedule.summary_png) {
    const size_t index = triples.size() / 2;
    const data::Sample s = triples.load(index);
    const int w = int(c.model.width), h = int(c.model.height);
    auto planar = [&](const data::ImageRGB& im) { return data::resize_to_planar(im, w, h); };
    std::optional<data::LabelMap> obj_map;
    const auto& item = triples.item(index);
    const fs::path obj_map_file = synth_obj_map_path(data.root, item.drive, item.frame);
    if (!item.right && fs::exists(obj_map_file)) obj_map = data::read_obj_map_png(obj_map_file);
    if (s.intrinsics) {
      const data::Intrinsics kk = data::scale_intrinsics(*s.intrinsics, s.target.width, s.target.height, w, h);
      summary_ = std::make_unique<SummaryWriter>(ctx, model, planar(s.sources.at(0)), planar(s.target),
                                                 planar(s.sources.at(1)),
                                                 std::array<float, 4>{float(kk.fx), float(kk.fy), float(kk.cx), float(kk.cy)},
                                                 obj_map);
    }
  }
  graph_ = std::make_unique<Graph>(ctx);
  input_ = graph_->input(Shape{1, 3, c.model.height, c.model.width}, "val_image");
  depth_ = ops::slice_channels(*graph_, model.depth().forward(*graph_, input_, nets::Mode::Infer).depth[0], 0, 1);
  graph_->fetch(depth_);
}

Validator::~Validator() = default;

eval::DepthEvalOptions Validator::options() const {
  eval::DepthEvalOptions o;
  o.median_scaling = !config_.stereo;  // a monocular model has no metric scale
  return o;
}

void Validator::write_summary(const fs::path& png) {
  if (summary_) summary_->write(png);
}

json Validator::run() {
  eval::DepthAccumulator acc(options());
  for (const Frame& f : frames_) {
    graph_->set_input(input_, f.image.data);
    graph_->run();
    data::Map d(int(config_.model.width), int(config_.model.height));
    d.data = graph_->read(depth_);
    const data::Map p = data::resize_bilinear(d, f.gt.width, f.gt.height);
    acc.add(p.data.data(), f.gt.values.data(), f.gt.width, f.gt.height);
  }
  json j = metrics_json(acc.result());
  j["median_scaling"] = options().median_scaling;
  return j;
}

}  // namespace epc::train
