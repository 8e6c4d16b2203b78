#include "infer/pipeline.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <exception>
#include <fstream>
#include <map>
#include <mutex>
#include <system_error>
#include <thread>

#include "data/image_ops.hpp"
#include "engine/error.hpp"
#include "infer/graphs.hpp"
#include "infer/progress.hpp"
#include "infer/work_queue.hpp"

namespace fs = std::filesystem;

namespace epc::infer {
namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

// One frame of the flattened input, with its place in its sequence.
struct Slot {
  const Sequence* sequence = nullptr;
  const Frame* frame = nullptr;
  size_t position = 0;  // index in the sequence
  bool has_prev = false, has_next = false;
  bool needs_depth = false;  // emitted, or the successor of an emitted frame
  bool pair = false;         // emitted with a successor: gets the flow / motion outputs
};

// A decoded frame: the original image for the outputs, the network-size image for the graphs.
struct LoadedFrame {
  size_t index = 0;
  data::ImageRGB original;
  NetImage net;
  Camera camera;          // original pixels
  data::Intrinsics net_k;  // network pixels
  std::string error;      // loading failed (the message names the file)
};

struct WriteJob {
  size_t order = 0;  // among the emitted frames
  FrameRecord record;
  std::shared_ptr<const LoadedFrame> frame;
  data::Map depth;
  std::optional<PairResult> pair;
};

std::vector<Slot> flatten(const Inputs& inputs, bool depth_only) {
  std::vector<Slot> slots;
  for (const Sequence& s : inputs.sequences)
    for (size_t p = 0; p < s.frames.size(); ++p) {
      Slot slot;
      slot.sequence = &s;
      slot.frame = &s.frames[p];
      slot.position = p;
      slot.has_prev = p > 0;
      slot.has_next = p + 1 < s.frames.size();
      slot.pair = !depth_only && slot.frame->emit() && slot.has_next;
      slot.needs_depth = slot.frame->emit() || (!depth_only && slot.has_prev && s.frames[p - 1].emit());
      slots.push_back(slot);
    }
  return slots;
}

nlohmann::json matrix12(const Eigen::Isometry3d& m) {  // the top 3 rows, row-major
  nlohmann::json a = nlohmann::json::array();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) a.push_back(m.matrix()(r, c));
  return a;
}

}  // namespace

Pipeline::Pipeline(Context& ctx, const fs::path& checkpoint, PipelineOptions options)
    : ctx_(ctx), checkpoint_(checkpoint), options_(std::move(options)) {
  if (options_.batch < 1) throw Error("--batch must be >= 1, got " + std::to_string(options_.batch));
  if (options_.writers < 1) throw Error("--writers must be >= 1, got " + std::to_string(options_.writers));
  if ((options_.width == 0) != (options_.height == 0))
    throw Error("inference size: give both width and height, or neither");
  if (options_.width != 0 && (options_.width < 64 || options_.height < 64 || options_.width % 64 != 0 ||
                              options_.height % 64 != 0))
    throw Error("--size " + std::to_string(options_.width) + "x" + std::to_string(options_.height) +
                ": width and height must be multiples of 64 (PWC-Net's six stride-2 levels)");
  std::error_code ec;
  if (!fs::is_regular_file(checkpoint, ec)) throw Error("checkpoint " + checkpoint.string() + ": file not found");
  nets::ModelConfig config = nets::read_model_config(checkpoint);
  if (options_.width != 0) {
    config.width = options_.width;
    config.height = options_.height;
  }
  model_ = std::make_unique<nets::Model>(ctx_, config);
  model_->load(checkpoint);
  freeze(*model_);
  nets_ = std::make_unique<InferenceNets>(ctx_, *model_);
  const GraphOptions graph_options{options_.profile};
  depth_graph_ = std::make_unique<DepthGraph>(ctx_, *nets_, options_.batch, graph_options);
  ++graphs_recorded_;
  if (!options_.depth_only) {
    pair_graph_ = std::make_unique<PairGraph>(ctx_, *nets_, options_.batch, graph_options);
    ++graphs_recorded_;
  }
}

Pipeline::~Pipeline() = default;

const nets::ModelConfig& Pipeline::config() const { return model_->config(); }

std::string Pipeline::profile_report() const {
  if (!options_.profile) return "";
  std::string s = "depth graph, last replay (batch " + std::to_string(options_.batch) + "):\n" +
                  Recorder::format_profile(depth_graph_->profile());
  if (pair_graph_)
    s += "pair graph (flow + motion + parse), last replay:\n" + Recorder::format_profile(pair_graph_->profile());
  return s;
}

RunSummary Pipeline::run(const Inputs& inputs) {
  const auto t_start = Clock::now();
  data::set_png_compression_level(options_.png_level);
  std::error_code ec;
  fs::create_directories(options_.out, ec);
  if (ec) throw Error(options_.out.string() + ": cannot create the output folder: " + ec.message());

  const std::vector<Slot> slots = flatten(inputs, options_.depth_only);
  const size_t B = size_t(options_.batch);
  const int net_w = int(config().width), net_h = int(config().height);
  const size_t replays_before_depth = depth_graph_->replays();
  const size_t replays_before_pair = pair_graph_ ? pair_graph_->replays() : 0;

  // Loader thread: decodes and resizes the frames in order, a few batches ahead.
  WorkQueue<std::shared_ptr<const LoadedFrame>> loaded(2 * B + 2);
  std::atomic<bool> cancel{false};
  std::thread loader([&] {
    for (size_t i = 0; i < slots.size() && !cancel; ++i) {
      auto f = std::make_shared<LoadedFrame>();
      f->index = i;
      try {
        f->original = slots[i].frame->load();
        if (f->original.width <= 0 || f->original.height <= 0)
          throw Error(slots[i].frame->source + ": empty image");
        f->net = data::resize_to_planar(f->original, net_w, net_h).data;
        f->camera = resolve_camera(*slots[i].frame, options_.camera, f->original.width, f->original.height);
        f->net_k = data::scale_intrinsics(f->camera.k, f->original.width, f->original.height, net_w, net_h);
      } catch (const std::exception& e) {
        f->error = e.what();
      }
      const bool failed = !f->error.empty();
      if (!loaded.push(std::move(f)) || failed) break;
    }
    loaded.close();
  });

  // Writer threads: resample and encode the finished frames (PNG encoding is the slowest host
  // step; frames are independent, so several threads share the queue).
  WorkQueue<WriteJob> writes(4 * size_t(options_.writers));
  std::vector<FrameRecord> records(inputs.emitted());
  std::exception_ptr write_error;
  std::mutex write_mutex;  // write_error, write_ms, progress
  double write_ms = 0;
  Progress progress(inputs.emitted(), options_.progress);
  std::vector<std::thread> writer_threads;
  for (int w = 0; w < options_.writers; ++w)
    writer_threads.emplace_back([&] {
      while (auto job = writes.pop()) {
        if (cancel) continue;
        try {
          const auto t0 = Clock::now();
          FrameData fd;
          fd.original = &job->frame->original;
          fd.camera = job->frame->camera;
          fd.depth = &job->depth;
          fd.pair = job->pair ? &*job->pair : nullptr;
          job->record.outputs = write_frame_outputs(options_.out, job->record.key, fd, options_.outputs);
          const double ms = ms_since(t0);
          job->record.ms += ms;
          std::lock_guard lock(write_mutex);
          write_ms += ms;
          progress.frame_done(job->record.key, job->record.ms);
          records.at(job->order) = std::move(job->record);
        } catch (...) {
          std::lock_guard lock(write_mutex);
          if (!write_error) write_error = std::current_exception();
          cancel = true;
        }
      }
    });
  // Stops and joins the loader and the writers however this function is left.
  struct Threads {
    std::atomic<bool>& cancel;
    WorkQueue<std::shared_ptr<const LoadedFrame>>& loaded;
    WorkQueue<WriteJob>& writes;
    std::thread& loader;
    std::vector<std::thread>& writers;
    void stop(bool abort) {
      if (abort) cancel = true;
      writes.close();
      for (std::thread& w : writers)
        if (w.joinable()) w.join();
      cancel = true;
      loaded.close();
      if (loader.joinable()) loader.join();
    }
    ~Threads() { stop(true); }
  } threads{cancel, loaded, writes, loader, writer_threads};
  auto check_writer = [&] {
    std::lock_guard lock(write_mutex);
    if (write_error) std::rethrow_exception(write_error);
  };

  std::map<size_t, std::shared_ptr<const LoadedFrame>> frames;
  std::map<size_t, data::Map> depth;
  std::map<size_t, PairResult> pairs;
  std::map<size_t, double> device_ms;
  std::vector<size_t> depth_todo, pair_todo;
  size_t next_pair = 0, next_write = 0, emitted_count = 0;
  bool loader_done = false;
  size_t events = 0;  // frames taken, batches run, frames written: a pass without any is a stall
  double depth_ms = 0, pair_ms = 0;
  Trajectory trajectory;
  const Sequence* trajectory_sequence = nullptr;
  size_t trajectory_position = 0;  // the sequence position whose pose trajectory holds

  auto run_depth = [&] {
    std::vector<const NetImage*> images;
    for (size_t i : depth_todo) images.push_back(&frames.at(i)->net);
    const auto t0 = Clock::now();
    std::vector<data::Map> maps = depth_graph_->run(images);
    const double ms = ms_since(t0);
    depth_ms += ms;
    for (size_t k = 0; k < depth_todo.size(); ++k) {
      depth[depth_todo[k]] = std::move(maps[k]);
      device_ms[depth_todo[k]] += ms / double(depth_todo.size());
    }
    depth_todo.clear();
    ++events;
  };
  auto run_pairs = [&](size_t count) {
    std::vector<PairFrame> batch;
    for (size_t k = 0; k < count; ++k) {
      const size_t i = pair_todo[k];
      PairFrame p;
      p.image_t = &frames.at(i)->net;
      p.image_next = &frames.at(i + 1)->net;
      // Without a t-1 (first frame, KITTI 2015's _10) MotionNet's t-1 slot gets t+1 again.
      p.image_prev = slots[i].has_prev ? &frames.at(i - 1)->net : p.image_next;
      p.depth_t = &depth.at(i);
      p.depth_next = &depth.at(i + 1);
      p.k = frames.at(i)->net_k;
      batch.push_back(p);
    }
    const auto t0 = Clock::now();
    std::vector<PairResult> results = pair_graph_->run(batch);
    const double ms = ms_since(t0);
    pair_ms += ms;
    for (size_t k = 0; k < count; ++k) {
      pairs[pair_todo[k]] = std::move(results[k]);
      device_ms[pair_todo[k]] += ms / double(count);
    }
    pair_todo.erase(pair_todo.begin(), pair_todo.begin() + long(count));
    ++events;
  };

  while (next_write < slots.size()) {
    const size_t events_before = events;
    // 1. Frames from the loader until a depth batch is full.
    while (!loader_done && depth_todo.size() < B) {
      auto item = loaded.pop();
      if (!item) {
        loader_done = true;
        break;
      }
      if (!(*item)->error.empty()) throw Error((*item)->error);
      const size_t i = (*item)->index;
      frames[i] = *item;
      ++events;
      if (slots[i].needs_depth) depth_todo.push_back(i);
    }
    if (!depth_todo.empty() && (depth_todo.size() >= B || loader_done)) run_depth();
    // 2. Pairs whose two depths exist, in order, a full batch at a time (the rest at the end).
    while (next_pair < slots.size()) {
      if (slots[next_pair].pair) {
        if (!depth.count(next_pair) || !depth.count(next_pair + 1)) break;
        pair_todo.push_back(next_pair);
      }
      ++next_pair;
    }
    const bool depth_finished = loader_done && depth_todo.empty();
    while (pair_todo.size() >= B || (depth_finished && !pair_todo.empty())) run_pairs(std::min(B, pair_todo.size()));
    // 3. Finished frames to the writer, in order.
    while (next_write < slots.size()) {
      const size_t i = next_write;
      const Slot& s = slots[i];
      if (!frames.count(i)) break;
      if (s.frame->emit()) {
        if (!depth.count(i) || (s.pair && !pairs.count(i))) break;
        WriteJob job;
        FrameRecord& r = job.record;
        r.key = s.frame->key;
        r.source = s.frame->source;
        r.sequence = s.sequence->name;
        r.ms = device_ms[i];
        if (!options_.depth_only) {
          if (trajectory_sequence != s.sequence || trajectory_position != s.position) {
            trajectory.restart();
            r.trajectory_start = true;
          }
          r.pose = trajectory.pose();
          trajectory_sequence = nullptr;
          if (s.pair) {
            r.motion_to_next = pairs.at(i).transform;
            trajectory.advance(*r.motion_to_next);
            trajectory_sequence = s.sequence;
            trajectory_position = s.position + 1;
          }
        }
        job.order = emitted_count++;
        job.frame = frames.at(i);
        job.depth = std::move(depth.at(i));
        if (s.pair) job.pair = std::move(pairs.at(i));
        check_writer();
        writes.push(std::move(job));
      }
      ++next_write;
      ++events;
    }
    // 4. Release what no later pair needs: frame j serves the pairs j - 1, j and j + 1, which
    //    are all done once frame j + 1 has gone to the writer.
    const size_t keep_from = next_write > 0 ? next_write - 1 : 0;
    depth.erase(depth.begin(), depth.lower_bound(keep_from));
    pairs.erase(pairs.begin(), pairs.lower_bound(next_write));
    frames.erase(frames.begin(), frames.lower_bound(keep_from));
    device_ms.erase(device_ms.begin(), device_ms.lower_bound(next_write));
    if (loader_done && next_write < slots.size() && events == events_before)
      throw Error("inference pipeline: no progress at frame " + slots[next_write].frame->source +
                  " (it was not loaded)");
  }
  threads.stop(false);
  check_writer();
  progress.finish();

  RunSummary summary;
  summary.frames = std::move(records);
  summary.seconds = std::chrono::duration<double>(Clock::now() - t_start).count();
  const double n = double(std::max<size_t>(1, summary.frames.size()));
  summary.ms_per_frame = summary.seconds * 1000.0 / n;
  summary.depth_ms_per_frame = depth_ms / n;
  summary.pair_ms_per_frame = pair_ms / n;
  summary.write_ms_per_frame = write_ms / n;
  summary.depth_replays = depth_graph_->replays() - replays_before_depth;
  summary.pair_replays = pair_graph_ ? pair_graph_->replays() - replays_before_pair : 0;
  summary.graphs_recorded = graphs_recorded_;

  if (!options_.depth_only) {
    std::vector<Eigen::Isometry3d> poses;
    for (const FrameRecord& r : summary.frames)
      if (r.pose) poses.push_back(*r.pose);
    data::write_kitti_poses(options_.out / "poses.txt", poses);
  }
  std::ofstream(options_.out / "summary.json") << summary_json(summary, inputs).dump(2) << "\n";
  return summary;
}

nlohmann::json Pipeline::summary_json(const RunSummary& s, const Inputs& inputs) const {
  using nlohmann::json;
  json frames = json::array();
  size_t pose_line = 0;
  for (const FrameRecord& r : s.frames) {
    json f = {{"key", r.key}, {"source", r.source}, {"sequence", r.sequence}, {"outputs", r.outputs}, {"ms", r.ms}};
    if (r.pose) {
      f["pose_line"] = pose_line++;
      f["trajectory_start"] = r.trajectory_start;
    }
    if (r.motion_to_next) f["motion_to_next"] = matrix12(*r.motion_to_next);
    frames.push_back(std::move(f));
  }
  return {{"frames", std::move(frames)},
          {"ms_per_frame", s.ms_per_frame},
          {"device", ctx_.info().name},
          {"device_type", ctx_.info().type_name()},
          {"model", nets::to_json(config())},
          {"checkpoint", checkpoint_.string()},
          {"input", {{"kind", input_kind_name(inputs.kind)}, {"camera", inputs.camera_note}}},
          {"batch", options_.batch},
          {"writers", options_.writers},
          {"size", {config().width, config().height}},
          {"depth_only", options_.depth_only},
          {"poses", options_.depth_only ? json(nullptr) : json("poses.txt")},
          {"timing",
           {{"seconds", s.seconds},
            {"depth_ms_per_frame", s.depth_ms_per_frame},
            {"pair_ms_per_frame", s.pair_ms_per_frame},
            {"write_ms_per_frame", s.write_ms_per_frame}}},
          {"graphs_recorded", s.graphs_recorded},
          {"replays", {{"depth", s.depth_replays}, {"pair", s.pair_replays}}}};
}

}  // namespace epc::infer
