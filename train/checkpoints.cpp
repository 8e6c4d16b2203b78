#include "train/checkpoints.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>

#include "engine/atomic_file.hpp"
#include "engine/error.hpp"

namespace epc::train {

namespace fs = std::filesystem;

namespace {

// An exclusive flock on `file`, released by the kernel whatever ends the process; returns its fd.
int lock_run_folder(const fs::path& file) {
  const int fd = ::open(file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) throw Error(file.string() + ": cannot open: " + std::strerror(errno));
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    ::close(fd);
    if (err == EWOULDBLOCK)
      throw Error(file.string() + ": another process is training into " + file.parent_path().parent_path().string());
    throw Error(file.string() + ": cannot lock: " + std::strerror(err));
  }
  return fd;
}

}  // namespace

std::vector<fs::path> list_checkpoints(const fs::path& out_dir) {
  std::vector<fs::path> out;
  const fs::path dir = out_dir / "checkpoints";
  if (!fs::is_directory(dir)) return out;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name.starts_with("step_") && name.ends_with(".safetensors")) out.push_back(e.path());
  }
  std::sort(out.begin(), out.end());  // zero-padded step numbers sort as numbers
  return out;
}

Checkpoints::Checkpoints(const fs::path& out_dir, const TrainConfig& config, int ranks, bool writer)
    : dir_(out_dir / "checkpoints"),
      config_(config),
      config_text_(to_json(config).dump()),
      ranks_(ranks),
      writer_(writer),
      keep_(config.schedule.keep_checkpoints) {
  if (writer) {
    fs::create_directories(dir_);
    lock_fd_ = lock_run_folder(dir_ / ".lock");
    remove_stale_temporaries(dir_);  // of a write that was killed; never listed as checkpoints
  }
  for (const auto& f : list_checkpoints(out_dir)) kept_.push_back(f);
}

Checkpoints::~Checkpoints() {
  if (lock_fd_ >= 0) ::close(lock_fd_);
}

fs::path Checkpoints::save(nets::Model& model, Adam& geometry, Adam& flow, const RunPosition& at) {
  char name[64];
  std::snprintf(name, sizeof name, "step_%08lld.safetensors", static_cast<long long>(at.global_step));
  const fs::path file = dir_ / name;
  const StageSpec& spec = kStageSpecs[size_t(at.stage)];
  if (writer_) {
    try {
      model.save(file,
                 {{"epc.train.config", config_text_},
                  {"epc.train.stage", std::to_string(at.stage)},
                  {"epc.train.stage_name", spec.name},
                  {"epc.train.stage_step", std::to_string(at.stage_step)},
                  {"epc.train.global_step", std::to_string(at.global_step)},
                  {"epc.train.loader_epoch", std::to_string(at.loader.epoch)},
                  {"epc.train.loader_position", std::to_string(at.loader.position)},
                  {"epc.train.ranks", std::to_string(ranks_)}},
                 &geometry, &flow);
    } catch (const Error& e) {
      throw Error(std::string(e.what()) + " (the last checkpoint, " +
                  (kept_.empty() ? std::string("none") : kept_.back().string()) + ", is unchanged)");
    }
  }
  if (kept_.empty() || kept_.back() != file) kept_.push_back(file);
  while (int(kept_.size()) > keep_) {
    std::error_code ec;  // one left behind is removed by the next save of a later run
    if (writer_) fs::remove(kept_.front(), ec);
    kept_.pop_front();
  }
  last_ = file;
  last_step_ = at.global_step;
  return file;
}

RunPosition Checkpoints::resume(nets::Model& model, Adam& geometry, Adam& flow) {
  if (kept_.empty()) throw Error("--resume: no checkpoint in " + dir_.string());
  const fs::path file = kept_.back();
  const std::map<std::string, std::string> meta = model.load(file, &geometry, &flow);
  auto get = [&](const char* key) -> const std::string& {
    const auto it = meta.find(key);
    if (it == meta.end()) throw Error("checkpoint " + file.string() + ": no '" + key + "' to resume from");
    return it->second;
  };
  if (!same_config(get("epc.train.config"), config_))
    throw Error("--resume: the configuration differs from the one " + file.string() +
                " was trained with; an exact resume needs the same configuration");
  // Written before data-parallel training existed: one process.
  const int ranks = meta.count("epc.train.ranks") ? std::stoi(meta.at("epc.train.ranks")) : 1;
  if (ranks != ranks_)
    throw Error("--resume: " + file.string() + " was written by a run of " + std::to_string(ranks) + " rank" +
                (ranks == 1 ? "" : "s") + ", this run has " + std::to_string(ranks_) +
                "; resume with the same number of ranks (the global batch and every rank's shard of it depend on it)");
  RunPosition at;
  at.stage = std::stoi(get("epc.train.stage"));
  at.stage_step = std::stoll(get("epc.train.stage_step"));
  at.global_step = std::stoll(get("epc.train.global_step"));
  at.loader.epoch = std::stoull(get("epc.train.loader_epoch"));
  at.loader.position = std::stoull(get("epc.train.loader_position"));
  if (at.stage < 0 || at.stage >= int(std::size(kStageSpecs)))
    throw Error("checkpoint " + file.string() + ": stage " + std::to_string(at.stage) + " is not a stage");
  return at;
}

}  // namespace epc::train
