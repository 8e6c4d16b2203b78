#include "train/trainer.hpp"

#include <cmath>
#include <cstdio>

#include "engine/atomic_file.hpp"
#include "engine/error.hpp"
#include "engine/fault_injection.hpp"
#include "engine/memory.hpp"

namespace epc::train {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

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

void write_json_file(const fs::path& file, const json& j) {
  const std::string text = j.dump(2) + "\n";
  write_file_atomically(file, {{text.data(), text.size()}});
}

// metrics.jsonl as it was when the checkpoint of `global_step` was written: the lines of later
// steps (logged before a kill or a failed write) and a last line cut short by a kill go, so that
// the resumed run logs them again, once.
void truncate_metrics(const fs::path& file, int64_t global_step) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return;
  std::string kept, line;
  bool changed = false;
  while (std::getline(in, line)) {
    if (in.eof()) {  // no newline: the write of this line was cut short
      changed = true;
      break;
    }
    const json j = json::parse(line, nullptr, false);
    if (j.is_object() && j.contains("global_step") && j["global_step"].is_number_integer() &&
        j["global_step"].get<int64_t>() > global_step) {
      changed = true;
      continue;
    }
    kept += line + "\n";
  }
  in.close();
  if (changed) write_file_atomically(file, {{kept.data(), kept.size()}});
}

void write_profile(const StageGraph& graph, const std::string& memory, const fs::path& file) {
  std::string text = memory + "\n";
  const auto rows = graph.profile();
  double total = 0;
  for (const auto& r : rows) total += r.ms;
  char buf[200];
  std::snprintf(buf, sizeof buf, "%-40s %7s %10s %6s %9s %8s\n", "op", "calls", "ms", "%", "GFLOP/s", "GB/s");
  text += buf;
  for (const auto& r : rows) {
    std::snprintf(buf, sizeof buf, "%-40s %7zu %10.3f %6.1f %9.2f %8.2f\n", r.op.c_str(), r.calls, r.ms,
                  100.0 * r.ms / std::max(total, 1e-9), r.ms > 0 ? r.flops / (r.ms * 1e6) : 0.0,
                  r.ms > 0 ? r.bytes / (r.ms * 1e6) : 0.0);
    text += buf;
  }
  std::snprintf(buf, sizeof buf, "%-40s %7s %10.3f\n", "total (device time of one step)", "", total);
  text += buf;
  write_file_atomically(file, {{text.data(), text.size()}});
}

}  // namespace

Trainer::Trainer(Context& ctx, const TrainConfig& config, const TrainOptions& options)
    : ctx_(ctx),
      config_(config),
      options_(options),
      comm_(options.comm ? *options.comm : static_cast<dist::Communicator&>(local_)),
      data_(open_train_data(config, options.data_dir)),
      model_(ctx, config.model),
      geometry_adam_(model_.geometry_params(), {config.depth_motion.lr}),
      flow_adam_(model_.flow_params(), {config.flow.lr}),
      checkpoints_(options.out_dir, config, comm_.size(), writer()),
      progress_(options.quiet || !writer()) {
  model_.init(config.seed);
  if (options.resume) {
    start_ = checkpoints_.resume(model_, geometry_adam_, flow_adam_);
  } else if (checkpoints_.any()) {
    throw Error("run folder " + options.out_dir.string() +
                " already holds checkpoints: pass --resume to continue it, or choose another --out");
  } else if (!options.init.empty()) {
    if (!fs::is_regular_file(options.init)) throw Error("--init: no file " + options.init.string());
    model_.load(options.init);
  }
  global_ = start_.global_step;
  if (!writer()) return;

  remove_stale_temporaries(options.out_dir);  // of a killed write of model.safetensors or config.json
  const fs::path metrics = options.out_dir / "metrics.jsonl";
  if (options.resume) truncate_metrics(metrics, global_);
  log_.open(metrics, options.resume ? std::ios::app : std::ios::trunc);
  if (!log_) throw Error(metrics.string() + ": cannot write");
  if (!options.resume) write_json_file(options.out_dir / "config.json", to_json(config));
  validator_ = std::make_unique<Validator>(ctx, model_, config, data_);
  if (validator_->active() && !options.resume) write_metrics({{"event", "baseline"}, {"train_mean", validator_->baseline()}});
}

void Trainer::write_metrics(const json& line) {
  log_ << line.dump() << "\n" << std::flush;
  if (!log_) throw Error((options_.out_dir / "metrics.jsonl").string() + ": write failed (disk full?)");
}

Trainer::~Trainer() = default;

TrainResult Trainer::run() {
  bool finished = true;
  try {
    for (const StageSpec& spec : kStageSpecs) {
      if (int(spec.stage) < start_.stage) continue;
      if (!run_stage(spec)) {
        finished = false;
        break;
      }
      start_ = RunPosition{int(spec.stage) + 1, 0, global_, {}};  // later stages start from their beginning
    }
    if (finished && writer())
      model_.save(options_.out_dir / "model.safetensors", {{"epc.train.config", checkpoints_.config_text()}});
  } catch (const RunStopped&) {
    throw;
  } catch (const std::exception& e) {
    if (comm_.size() == 1) throw;
    // Outside the step's exchange (a checkpoint, validation): this rank alone knows.
    throw Error("rank " + std::to_string(comm_.rank()) + ", after step " + std::to_string(global_) + ": " + e.what());
  }
  result_.steps_done = global_;
  result_.finished = finished;
  result_.last_checkpoint = checkpoints_.last();
  // No rank returns before rank 0's last checkpoint and model are on disk: a caller that goes on
  // to read them (a resume in the same process) would otherwise race rank 0's writes.
  comm_.barrier();
  return result_;
}

bool Trainer::run_stage(const StageSpec& spec) {
  const int64_t steps = stage_steps(config_, spec);
  const bool resumed_here = int(spec.stage) == start_.stage;
  int64_t step = resumed_here ? start_.stage_step : 0;
  if (steps == 0 || step >= steps) return true;
  if (out_of_steps()) return false;
  progress_.message(std::string("stage ") + spec.name + ": recording the step graph");
  ctx_.allocator().reset_peak();
  StageGraph graph(ctx_, model_, config_, spec, optimizer(spec.trains), {.profile = options_.profile});
  data::Loader loader(data_.train, loader_options(config_, spec, comm_.size(), comm_.rank()),
                      resumed_here ? start_.loader : data::LoaderState{});
  GradientSync sync(parameters(model_, spec.trains), comm_, config_.train.grad_accumulation);
  first_window_ = true;
  batch_ = data::Batch{};
  Window window;
  while (step < steps) {
    if (out_of_steps()) {
      if (checkpoints_.last_saved_step() != global_) checkpoint(spec, step, loader.state());
      progress_.end_stage();
      return false;
    }
    const StepLosses losses = this->step(graph, loader, sync, step, steps);
    ++step;
    ++global_;
    ++window.steps;
    window.allreduce_s += sync.allreduce_seconds();
    window.sync_s += sync.host_seconds();
    if (options_.after_step) options_.after_step(global_, model_);
    if (window.sum.terms.empty()) {
      window.sum = losses;
    } else {
      window.sum.total += losses.total;
      for (size_t i = 0; i < losses.terms.size(); ++i) window.sum.terms[i].second += losses.terms[i].second;
    }
    if (step % config_.schedule.log_every == 0 || step == steps) log(graph, step, steps, window);
    else progress_.update(spec, step, steps, rate_, losses, false);
    // Validation first: a checkpoint covers everything of its step (its metrics lines and
    // summary), so a run resumed from it logs and writes exactly what an uninterrupted one would.
    if (validator_ && validator_->active() && (global_ % config_.schedule.validate_every == 0 || step == steps)) validate(spec);
    if (global_ % config_.schedule.checkpoint_every == 0 || step == steps) checkpoint(spec, step, loader.state());
  }
  progress_.end_stage();
  return true;
}

double Trainer::micro_batches(StageGraph& graph, data::Loader& loader, GradientSync& sync, std::span<double> losses,
                              std::exception_ptr& error) {
  try {
    for (int k = 0; k < config_.train.grad_accumulation; ++k) {
      if (!loader.next(batch_)) throw Error("the training loader ran out of samples");
      graph.set_batch(batch_);
      graph.run_gradients();
      const StepLosses l = graph.losses();
      // 1 + the index of the first non-finite value of (total, terms...): the step stops there.
      if (!std::isfinite(l.total)) return 1;
      for (size_t i = 0; i < l.terms.size(); ++i)
        if (!std::isfinite(l.terms[i].second)) return double(2 + i);
      losses[0] += double(l.total);
      for (size_t i = 0; i < l.terms.size(); ++i) losses[1 + i] += double(l.terms[i].second);
      sync.add_micro_batch();
    }
  } catch (...) {
    error = std::current_exception();
    return -1;
  }
  return 0;
}

StepLosses Trainer::step(StageGraph& graph, data::Loader& loader, GradientSync& sync, int64_t step, int64_t steps) {
  const StageSpec& spec = graph.spec();
  const std::vector<std::string> names = graph.term_names();
  // This rank's [status, total, terms...] (sums over its micro-batches), then every rank's.
  std::vector<double> mine(2 + names.size(), 0.0);
  std::exception_ptr error;
  mine[0] = micro_batches(graph, loader, sync, std::span(mine).subspan(1), error);
  const std::vector<double> all = comm_.allgather(mine);
  const size_t width = mine.size();
  for (int r = 0; r < comm_.size(); ++r) {
    const double status = all[size_t(r) * width];
    if (status == 0) continue;
    const bool alone = comm_.size() == 1;
    const std::string at = alone ? std::string()
                                 : "rank " + std::to_string(r) + ", step " + std::to_string(global_ + 1) + ": ";
    if (status < 0) {  // the failing rank says why; the others only stop
      if (alone) std::rethrow_exception(error);
      if (r != comm_.rank()) throw RunStopped(at + "stopped (the message of rank " + std::to_string(r) + ")", false);
      try {
        std::rethrow_exception(error);
      } catch (const std::exception& e) {
        throw RunStopped(at + e.what(), true);
      }
    }
    const size_t term = size_t(status) - 1;
    const std::string message = at + "non-finite loss term '" + (term == 0 ? std::string("loss") : names[term - 1]) +
                                "' at stage " + spec.name + " step " + std::to_string(step + 1) + " (global step " +
                                std::to_string(global_ + 1) + "); the last good checkpoint is " +
                                (checkpoints_.last().empty() ? std::string("none") : checkpoints_.last().string());
    if (alone) throw Error(message);
    throw RunStopped(message, comm_.root());
  }
  // The step's losses: each rank's mean over its micro-batches, averaged over the ranks in rank order.
  const double parts = double(config_.train.grad_accumulation);
  std::vector<double> mean(width - 1, 0.0);
  for (int r = 0; r < comm_.size(); ++r)
    for (size_t i = 0; i + 1 < width; ++i) mean[i] += all[size_t(r) * width + 1 + i] / parts;
  StepLosses losses;
  losses.total = float(mean[0] / double(comm_.size()));
  for (size_t i = 0; i < names.size(); ++i) losses.terms.emplace_back(names[i], float(mean[1 + i] / double(comm_.size())));

  sync.finish_step();
  // The learning rate decays linearly to lr * lr_decay at the stage's last step.
  const StageConfig& sc = config_.*spec.schedule;
  const float progress = steps > 1 ? float(step) / float(steps - 1) : 0.0f;
  optimizer(spec.trains).set_lr(sc.lr * (1.0f - (1.0f - sc.lr_decay) * progress));
  fault::kill_point("step:" + std::to_string(global_ + 1));
  graph.run_update();
  return losses;
}

void Trainer::log(const StageGraph& graph, int64_t step, int64_t steps, Window& window) {
  const StageSpec& spec = graph.spec();
  const double secs = std::chrono::duration<double>(Clock::now() - window.start).count();
  rate_ = double(window.steps) / std::max(secs, 1e-9);
  StepLosses mean = window.sum;
  mean.total /= float(window.steps);
  for (auto& term : mean.terms) term.second /= float(window.steps);
  json line{{"event", "train"}, {"stage", spec.name}, {"step", step},       {"global_step", global_},
            {"lr", optimizer(spec.trains).lr()},      {"steps_per_s", rate_}, {"epoch", batch_.epoch},
            {"loss", mean.total}};
  for (const auto& [name, v] : mean.terms) line[name] = v;
  if (comm_.size() > 1 || config_.train.grad_accumulation > 1) {
    line["ranks"] = comm_.size();
    line["global_batch"] = comm_.size() * config_.train.grad_accumulation * (config_.*spec.schedule).batch;
    line["allreduce_ms"] = 1e3 * window.allreduce_s / double(window.steps);  // rank 0's
    line["sync_ms"] = 1e3 * window.sync_s / double(window.steps);
  }
  if (writer()) write_metrics(line);
  if (first_window_) {
    result_.first_loss = mean.total;
    if (options_.profile && writer()) {
      const std::string memory = memory_line(ctx_.allocator().stats(), graph.memory());
      progress_.message(std::string("stage ") + spec.name + ": " + memory);
      write_profile(graph, memory, options_.out_dir / (std::string("profile_") + spec.name + ".txt"));
    }
  }
  result_.last_loss = mean.total;
  first_window_ = false;
  progress_.update(spec, step, steps, rate_, mean, true);
  window = Window{};
}

void Trainer::checkpoint(const StageSpec& spec, int64_t stage_step, const data::LoaderState& loader) {
  checkpoints_.save(model_, geometry_adam_, flow_adam_, RunPosition{int(spec.stage), stage_step, global_, loader});
}

void Trainer::validate(const StageSpec& spec) {
  const json v = validator_->run();
  fault::kill_point("validation:" + std::to_string(global_));
  write_metrics({{"event", "validation"}, {"stage", spec.name}, {"global_step", global_}, {"depth", v}});
  char buf[200];
  std::snprintf(buf, sizeof buf, "validation @%lld: abs_rel %.4f rmse %.3f a1 %.3f (train-mean abs_rel %.4f)",
                static_cast<long long>(global_), v["abs_rel"].get<double>(), v["rmse"].get<double>(),
                v["a1"].get<double>(), validator_->baseline().value("abs_rel", 0.0));
  progress_.message(buf);
  if (config_.schedule.summary_png) {
    char name[64];
    std::snprintf(name, sizeof name, "summary_%08lld.png", static_cast<long long>(global_));
    validator_->write_summary(options_.out_dir / name);
  }
}

TrainResult train(Context& ctx, const TrainConfig& config, const TrainOptions& options) {
  return Trainer(ctx, config, options).run();
}

}  // namespace epc::train
