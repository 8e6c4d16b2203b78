#include "train/trainer.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <fstream>
#include <set>

#include "data/datasets.hpp"
#include "data/image_ops.hpp"
#include "data/loader.hpp"
#include "data/maps.hpp"
#include "engine/error.hpp"
#include "engine/memory.hpp"
#include "engine/ops/concat.hpp"
#include "eval/depth_metrics.hpp"
#include "train/stage_graph.hpp"
#include "train/summary.hpp"

namespace epc::train {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

constexpr Stage kStages[] = {Stage::DepthMotion, Stage::Flow, Stage::Hmp};

int64_t stage_steps(const TrainConfig& c, Stage s) {
  return stage_config(c, s).steps;
}

// "<date>/<drive>_sync" of every drive under a KITTI raw root, sorted.
std::vector<std::string> list_drives(const fs::path& root) {
  std::vector<std::string> out;
  for (const auto& date : fs::directory_iterator(root)) {
    if (!date.is_directory()) continue;
    for (const auto& drive : fs::directory_iterator(date.path()))
      if (drive.is_directory() && drive.path().filename().string().ends_with("_sync"))
        out.push_back(date.path().filename().string() + "/" + drive.path().filename().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

struct Datasets {
  std::shared_ptr<data::KittiRawDataset> train, val;
  fs::path val_root;
};

Datasets open_datasets(const TrainConfig& c, const fs::path& root) {
  if (!fs::is_directory(root)) throw Error("training data folder " + root.string() + " does not exist");
  const std::vector<std::string> drives = list_drives(root);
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
  Datasets ds;
  ds.train = std::make_shared<data::KittiRawDataset>(o);
  if (ds.train->size() == 0) throw Error("no training samples under " + root.string());
  if (!held_out.empty()) {
    data::KittiRawOptions v;
    v.root = root;
    v.drives = c.data.val_drives;
    v.source_offsets = {};
    v.stereo = false;
    ds.val = std::make_shared<data::KittiRawDataset>(v);
    ds.val_root = root;
  }
  return ds;
}

fs::path gt_depth_path(const data::KittiRawDataset& ds, size_t index) {
  const auto& item = ds.item(index);
  char frame[16];
  std::snprintf(frame, sizeof frame, "%010lld.png", item.frame);
  return ds.image_path(item.drive, item.frame, item.right).parent_path().parent_path().parent_path() / "proj_depth" /
         "groundtruth" / (item.right ? "image_03" : "image_02") / frame;
}

json metrics_json(const eval::DepthMetrics& m) {
  return {{"abs_rel", m.abs_rel}, {"sq_rel", m.sq_rel}, {"rmse", m.rmse}, {"rmse_log", m.rmse_log},
          {"a1", m.a1},           {"a2", m.a2},         {"a3", m.a3},     {"images", m.images}};
}

// Depth on held-out frames: DepthNet in inference mode, one frame per replay of one recorded
// graph, prediction resized to the ground truth, the standard metrics (median scaling for
// models trained without stereo), and the train-mean baseline on the same frames.
class Validator {
 public:
  Validator(Context& ctx, nets::Model& model, const TrainConfig& c, const Datasets& ds) : config_(c) {
    if (!ds.val || ds.val->size() == 0) return;
    const size_t n = ds.val->size(), k = std::min<size_t>(n, size_t(std::max(1, c.data.val_frames)));
    for (size_t i = 0; i < k; ++i) {
      const size_t index = (i * n) / k + n / (2 * k);
      const fs::path gt = gt_depth_path(*ds.val, index);
      if (!fs::exists(gt)) continue;
      Frame f;
      const data::Sample s = ds.val->load(index);
      f.image = data::resize_to_planar(s.target, int(c.model.width), int(c.model.height));
      f.gt = data::read_kitti_scalar_png(gt);
      f.id = s.id;
      frames_.push_back(std::move(f));
    }
    if (frames_.empty()) return;
    // Train-mean baseline from the ground truth of up to 64 training frames, where present.
    eval::MeanDepthBaseline mean_depth(options());
    const size_t tn = ds.train->size(), tk = std::min<size_t>(tn, 64);
    for (size_t i = 0; i < tk; ++i) {
      const fs::path gt = gt_depth_path(*ds.train, (i * tn) / tk);
      if (!fs::exists(gt)) continue;
      const data::ScalarMap m = data::read_kitti_scalar_png(gt);
      mean_depth.add_training_gt(m.values.data(), m.values.size());
    }
    if (mean_depth.pixels() > 0) {
      eval::DepthAccumulator acc(options());
      for (const Frame& f : frames_) {
        const auto p = mean_depth.prediction(f.gt.width, f.gt.height);
        acc.add(p.data(), f.gt.values.data(), f.gt.width, f.gt.height);
      }
      baseline_ = metrics_json(acc.result());
      baseline_["mean_depth"] = mean_depth.mean_depth();
    }
    // The summary's consecutive frames: the middle sample of the held-out drives.
    data::KittiRawOptions o;
    o.root = ds.val_root;
    o.drives = c.data.val_drives;
    o.stereo = false;
    const data::KittiRawDataset triples(o);
    if (triples.size() > 0 && c.schedule.summary_png) {
      const data::Sample s = triples.load(triples.size() / 2);
      const int w = int(c.model.width), h = int(c.model.height);
      auto planar = [&](const data::ImageRGB& im) { return data::resize_to_planar(im, w, h); };
      if (s.intrinsics) {
        const data::Intrinsics kk = data::scale_intrinsics(*s.intrinsics, s.target.width, s.target.height, w, h);
        summary_ = std::make_unique<SummaryWriter>(ctx, model, planar(s.sources.at(0)), planar(s.target),
                                                   planar(s.sources.at(1)),
                                                   std::array<float, 4>{float(kk.fx), float(kk.fy), float(kk.cx), float(kk.cy)});
      }
    }
    graph_ = std::make_unique<Graph>(ctx);
    input_ = graph_->input(Shape{1, 3, c.model.height, c.model.width}, "val_image");
    depth_ = ops::slice_channels(*graph_, model.depth().forward(*graph_, input_, false).depth[0], 0, 1);
    graph_->fetch(depth_);
  }

  bool active() const { return graph_ != nullptr; }
  const json& baseline() const { return baseline_; }
  void write_summary(const fs::path& png) {
    if (summary_) summary_->write(png);
  }

  json run() {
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

 private:
  struct Frame {
    std::string id;
    data::PlanarImage image;
    data::ScalarMap gt;
  };
  eval::DepthEvalOptions options() const {
    eval::DepthEvalOptions o;
    o.median_scaling = !config_.stereo;  // a monocular model has no metric scale
    return o;
  }
  const TrainConfig& config_;
  std::vector<Frame> frames_;
  json baseline_;
  std::unique_ptr<SummaryWriter> summary_;
  std::unique_ptr<Graph> graph_;
  Tensor input_, depth_;
};

std::string format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "--:--";
  const long s = long(seconds + 0.5);
  char buf[32];
  if (s >= 3600) std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
  else std::snprintf(buf, sizeof buf, "%02ld:%02ld", s / 60, s % 60);
  return buf;
}

// Progress on a terminal: one line redrawn in place; otherwise plain lines per log window.
class Progress {
 public:
  explicit Progress(bool quiet) : quiet_(quiet), tty_(isatty(STDOUT_FILENO) != 0) {}
  void update(Stage s, int64_t step, int64_t steps, double rate, const std::vector<std::pair<std::string, float>>& terms,
              bool log_line) {
    if (quiet_ || (!tty_ && !log_line)) return;
    std::string line;
    char buf[160];
    const int width = 24, filled = int(double(width) * double(step) / double(std::max<int64_t>(steps, 1)));
    std::snprintf(buf, sizeof buf, "[%-12s] %6lld/%-6lld |%s%s| %5.2f steps/s ETA %s", stage_name(s),
                  static_cast<long long>(step), static_cast<long long>(steps), std::string(size_t(filled), '#').c_str(),
                  std::string(size_t(width - filled), ' ').c_str(), rate,
                  format_duration(rate > 0 ? double(steps - step) / rate : -1).c_str());
    line = buf;
    for (const auto& [name, v] : terms) {
      std::snprintf(buf, sizeof buf, " %s %.4g", name.c_str(), double(v));
      line += buf;
    }
    if (tty_) std::printf("\r\033[K%s", line.c_str());
    else std::printf("%s\n", line.c_str());
    std::fflush(stdout);
  }
  void message(const std::string& m) {
    if (quiet_) return;
    std::printf(tty_ ? "\r\033[K%s\n" : "%s\n", m.c_str());
    std::fflush(stdout);
  }
  void end_stage() {
    if (!quiet_ && tty_) std::printf("\n");
  }

 private:
  bool quiet_, tty_;
};

double mib(uint64_t bytes) { return double(bytes) / double(1 << 20); }

// One line: the peak of tensor memory in use while the stage ran, and how the step's own
// tensors were placed (docs/engine.md, "Memory reuse").
std::string memory_line(const MemoryStats& stats, const GraphMemory& m) {
  char buf[400];
  if (m.shared_tensors + m.kept_tensors == 0) {
    std::snprintf(buf, sizeof buf, "device memory: peak %.1f MiB in use (this stage, with the model and optimizer); "
                  "no memory reuse", mib(stats.peak_in_use));
    return buf;
  }
  std::snprintf(buf, sizeof buf,
                "device memory: peak %.1f MiB in use (this stage, with the model and optimizer); the step's "
                "tensors: %zu sharing %zu arena(s) of %.1f MiB (%.1f MiB without reuse, at most %.1f MiB live at "
                "once), %zu kept apart (%.1f MiB)",
                mib(stats.peak_in_use), m.shared_tensors, m.arenas, mib(m.arena_bytes), mib(m.shared_bytes),
                mib(m.peak_live_bytes), m.kept_tensors, mib(m.kept_bytes));
  return buf;
}

void write_profile(const StageGraph& graph, const std::string& memory, const fs::path& file) {
  std::ofstream out(file);
  out << memory << "\n";
  const auto rows = graph.profile();
  double total = 0;
  for (const auto& r : rows) total += r.ms;
  char buf[200];
  std::snprintf(buf, sizeof buf, "%-40s %7s %10s %6s %9s %8s\n", "op", "calls", "ms", "%", "GFLOP/s", "GB/s");
  out << buf;
  for (const auto& r : rows) {
    std::snprintf(buf, sizeof buf, "%-40s %7zu %10.3f %6.1f %9.2f %8.2f\n", r.op.c_str(), r.calls, r.ms,
                  100.0 * r.ms / std::max(total, 1e-9), r.ms > 0 ? r.flops / (r.ms * 1e6) : 0.0,
                  r.ms > 0 ? r.bytes / (r.ms * 1e6) : 0.0);
    out << buf;
  }
  std::snprintf(buf, sizeof buf, "%-40s %7s %10.3f\n", "total (device time of one step)", "", total);
  out << buf;
}

struct ResumePoint {
  int stage = 0;
  int64_t stage_step = 0, global_step = 0;
  data::LoaderState loader;
  fs::path file;
};

fs::path checkpoint_dir(const fs::path& out) { return out / "checkpoints"; }

}  // namespace

std::vector<fs::path> list_checkpoints(const fs::path& out_dir) {
  std::vector<fs::path> out;
  const fs::path dir = checkpoint_dir(out_dir);
  if (!fs::is_directory(dir)) return out;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name.starts_with("step_") && name.ends_with(".safetensors")) out.push_back(e.path());
  }
  std::sort(out.begin(), out.end());  // zero-padded step numbers sort as numbers
  return out;
}

TrainResult train(Context& ctx, const TrainConfig& config, const TrainOptions& options) {
  const Datasets ds = open_datasets(config, options.data_dir);
  fs::create_directories(checkpoint_dir(options.out_dir));
  const std::string config_text = to_json(config).dump();

  nets::Model model(ctx, config.model);
  model.init(config.seed);
  Adam geometry_adam(model.geometry_params(), {config.depth_motion.lr});
  Adam flow_adam(model.flow_params(), {config.flow.lr});

  ResumePoint at;
  if (options.resume) {
    const auto files = list_checkpoints(options.out_dir);
    if (files.empty()) throw Error("--resume: no checkpoint in " + checkpoint_dir(options.out_dir).string());
    at.file = files.back();
    const auto meta = model.load(at.file, &geometry_adam, &flow_adam);
    auto get = [&](const char* key) -> const std::string& {
      const auto it = meta.find(key);
      if (it == meta.end()) throw Error("checkpoint " + at.file.string() + ": no '" + key + "' to resume from");
      return it->second;
    };
    if (!same_config(get("epc.train.config"), config))
      throw Error("--resume: the configuration differs from the one " + at.file.string() +
                  " was trained with; an exact resume needs the same configuration");
    at.stage = std::stoi(get("epc.train.stage"));
    at.stage_step = std::stoll(get("epc.train.stage_step"));
    at.global_step = std::stoll(get("epc.train.global_step"));
    at.loader.epoch = std::stoull(get("epc.train.loader_epoch"));
    at.loader.position = std::stoull(get("epc.train.loader_position"));
  } else if (!list_checkpoints(options.out_dir).empty()) {
    throw Error("run folder " + options.out_dir.string() +
                " already holds checkpoints: pass --resume to continue it, or choose another --out");
  } else if (!options.init.empty()) {
    if (!fs::is_regular_file(options.init)) throw Error("--init: no file " + options.init.string());
    model.load(options.init);
  }

  std::ofstream log(options.out_dir / "metrics.jsonl", options.resume ? std::ios::app : std::ios::trunc);
  if (!log) throw Error("cannot write " + (options.out_dir / "metrics.jsonl").string());
  if (!options.resume) {
    std::ofstream(options.out_dir / "config.json") << to_json(config).dump(2) << "\n";
  }
  Progress progress(options.quiet);
  Validator validator(ctx, model, config, ds);
  if (validator.active() && !options.resume)
    log << json{{"event", "baseline"}, {"train_mean", validator.baseline()}}.dump() << "\n" << std::flush;

  TrainResult result;
  result.steps_done = at.global_step;
  int64_t global = at.global_step;
  std::deque<fs::path> kept;
  for (const auto& f : list_checkpoints(options.out_dir)) kept.push_back(f);

  int64_t last_saved = -1;
  auto save = [&](Stage s, int64_t stage_step, const data::LoaderState& ls) {
    last_saved = global;
    char name[64];
    std::snprintf(name, sizeof name, "step_%08lld.safetensors", static_cast<long long>(global));
    const fs::path file = checkpoint_dir(options.out_dir) / name;
    model.save(file,
               {{"epc.train.config", config_text},
                {"epc.train.stage", std::to_string(int(s))},
                {"epc.train.stage_name", stage_name(s)},
                {"epc.train.stage_step", std::to_string(stage_step)},
                {"epc.train.global_step", std::to_string(global)},
                {"epc.train.loader_epoch", std::to_string(ls.epoch)},
                {"epc.train.loader_position", std::to_string(ls.position)}},
               &geometry_adam, &flow_adam);
    if (kept.empty() || kept.back() != file) kept.push_back(file);
    while (int(kept.size()) > config.schedule.keep_checkpoints) {
      fs::remove(kept.front());
      kept.pop_front();
    }
    result.last_checkpoint = file;
  };

  bool stopped = false;
  for (const Stage s : kStages) {
    const int64_t steps = stage_steps(config, s);
    if (steps == 0 || int(s) < at.stage) continue;
    int64_t step = int(s) == at.stage ? at.stage_step : 0;
    if (step >= steps) continue;
    if (options.max_steps && global >= *options.max_steps) {
      stopped = true;
      break;
    }
    const StageConfig& sc = stage_config(config, s);
    Adam& adam = s == Stage::Flow ? flow_adam : geometry_adam;
    progress.message(std::string("stage ") + stage_name(s) + ": recording the step graph");
    ctx.allocator().reset_peak();
    StageGraph graph(ctx, model, config, s, adam, options.profile);
    data::Loader loader(ds.train, loader_options(config, s), int(s) == at.stage ? at.loader : data::LoaderState{});
    data::Batch batch;
    auto window_start = Clock::now();
    int64_t window_steps = 0;
    std::vector<std::pair<std::string, float>> window_sum;
    double rate = 0;
    bool first_window = true;
    while (step < steps) {
      if (options.max_steps && global >= *options.max_steps) {
        stopped = true;
        if (last_saved != global) save(s, step, loader.state());
        break;
      }
      if (!loader.next(batch)) throw Error("the training loader ran out of samples");
      const float progress_frac = steps > 1 ? float(step) / float(steps - 1) : 0.0f;
      adam.set_lr(sc.lr * (1.0f - (1.0f - sc.lr_decay) * progress_frac));
      graph.set_batch(batch);
      graph.run();
      const auto terms = graph.terms();
      for (const auto& [name, v] : terms)
        if (!std::isfinite(v))
          throw Error("non-finite loss term '" + name + "' at stage " + stage_name(s) + " step " +
                      std::to_string(step + 1) + " (global step " + std::to_string(global + 1) +
                      "); the last good checkpoint is " +
                      (result.last_checkpoint.empty() ? std::string("none") : result.last_checkpoint.string()));
      ++step;
      ++global;
      ++window_steps;
      if (window_sum.empty()) window_sum = terms;
      else
        for (size_t i = 0; i < terms.size(); ++i) window_sum[i].second += terms[i].second;
      const bool log_now = step % config.schedule.log_every == 0 || step == steps;
      if (log_now) {
        const double secs = std::chrono::duration<double>(Clock::now() - window_start).count();
        rate = double(window_steps) / std::max(secs, 1e-9);
        json line{{"event", "train"}, {"stage", stage_name(s)}, {"step", step},   {"global_step", global},
                  {"lr", adam.lr()},  {"steps_per_s", rate},     {"epoch", batch.epoch}};
        for (auto& [name, v] : window_sum) {
          v /= float(window_steps);
          line[name] = v;
        }
        log << line.dump() << "\n" << std::flush;
        if (first_window) result.first_loss = window_sum[0].second;
        if (first_window && options.profile) {
          const std::string memory = memory_line(ctx.allocator().stats(), graph.memory());
          progress.message(std::string("stage ") + stage_name(s) + ": " + memory);
          write_profile(graph, memory, options.out_dir / (std::string("profile_") + stage_name(s) + ".txt"));
        }
        result.last_loss = window_sum[0].second;
        first_window = false;
        progress.update(s, step, steps, rate, window_sum, true);
        window_sum.clear();
        window_steps = 0;
        window_start = Clock::now();
      } else {
        progress.update(s, step, steps, rate, terms, false);
      }
      if (global % config.schedule.checkpoint_every == 0 || step == steps) save(s, step, loader.state());
      if (validator.active() && (global % config.schedule.validate_every == 0 || step == steps)) {
        json v = validator.run();
        log << json{{"event", "validation"}, {"stage", stage_name(s)}, {"global_step", global}, {"depth", v}}.dump()
            << "\n"
            << std::flush;
        char buf[200];
        std::snprintf(buf, sizeof buf, "validation @%lld: abs_rel %.4f rmse %.3f a1 %.3f (train-mean abs_rel %.4f)",
                      static_cast<long long>(global), v["abs_rel"].get<double>(), v["rmse"].get<double>(),
                      v["a1"].get<double>(), validator.baseline().value("abs_rel", 0.0));
        progress.message(buf);
        if (config.schedule.summary_png) {
          char name[64];
          std::snprintf(name, sizeof name, "summary_%08lld.png", static_cast<long long>(global));
          validator.write_summary(options.out_dir / name);
        }
      }
    }
    progress.end_stage();
    if (stopped) break;
    at.stage = int(s) + 1;  // later stages start from their beginning
    at.stage_step = 0;
    at.loader = {};
  }
  result.steps_done = global;
  result.finished = !stopped;
  if (result.finished) model.save(options.out_dir / "model.safetensors", {{"epc.train.config", config_text}});
  return result;
}

}  // namespace epc::train
