#pragma once
// Batching: background threads load, resize, flip and colour-jitter samples of a Dataset into
// float NCHW batches in [0, 1], ready to upload; a bounded queue keeps them ahead of the
// consumer. Everything random is a function of (seed, epoch, position), never of thread
// timing, so the same seed gives the same batches, and a run resumes exactly from a
// LoaderState saved in a checkpoint. Conventions: docs/data.md.
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "data/datasets.hpp"
#include "data/image_ops.hpp"

namespace epc::data {

// Defaults follow monodepth2: flip with probability 0.5; with probability 0.5 a colour jitter
// with brightness, contrast and saturation factors from [1 - x, 1 + x] (x = 0.2) and a hue
// shift from [-0.1, 0.1] turns; the same jitter for every image of a sample.
struct Augmentation {
  double flip_probability = 0.5;
  double color_probability = 0.5;
  double brightness = 0.2, contrast = 0.2, saturation = 0.2, hue = 0.1;
};

struct LoaderOptions {
  int batch_size = 4;
  int width = 416, height = 128;  // training size; images are resized to it (image_ops.hpp)
  bool shuffle = true;
  uint64_t seed = 0;
  bool augment = false;           // flip + colour jitter as in `augmentation`
  Augmentation augmentation;
  int sources = -1;               // temporal sources per sample in the batch; -1 = the dataset's num_sources()
  // Fill Batch::stereo. The dataset must have a stereo image for every sample. Only then a flip
  // swaps the cameras (see Batch).
  bool stereo = false;
  bool keep_unjittered = false;   // also the un-jittered images (*_plain), e.g. for the photometric loss
  bool require_intrinsics = true; // a sample without intrinsics is an error (false: zeros)
  bool drop_last = true;          // a short batch at an epoch's end is dropped (fixed-size graph inputs)
  uint64_t epochs = 0;            // stop after this many epochs; 0 = endless
  int threads = 2;                // background loading threads; 0 = load on the caller's thread
  int prefetch_batches = 3;       // how many batches the threads may prepare ahead
  // Nice value of the loading threads (Linux; 0 leaves them at the process's). On a CPU device
  // the loaders share the cores with the device's threads, whose dispatches each wait for their
  // slowest thread: at 19 the loaders take the idle moments instead (docs/data.md).
  int thread_nice = 19;
  // A sample whose load fails (unreadable, truncated, wrong bit depth, size mismatch) is
  // skipped and counted in skipped(); without it, next() throws that sample's Error.
  bool skip_bad = false;
  // Data-parallel shards. The stream is cut into global batches of `shards` batches
  // (batch_size * shards samples of one epoch; a short one at an epoch's end is dropped), and
  // this loader serves batches [shard_begin, shard_end) of each, in order. What a sample is and
  // how it is augmented depends on its place in the global batch only, so the loaders of all
  // shards together serve exactly the batches of one loader with batch_size * shards.
  // shards > 1 needs drop_last and no skip_bad (a skip would shift one shard only).
  int shards = 1, shard_begin = 0, shard_end = 1;
};

// Where the loader is in its sample stream: epoch, and position within that epoch's order.
// Saved with a checkpoint; a Loader built with the same dataset, options and this state
// continues with exactly the batches the original would have produced next.
struct LoaderState {
  uint64_t epoch = 0;
  uint64_t position = 0;
  bool operator==(const LoaderState&) const = default;
};

struct Batch {
  int n = 0, height = 0, width = 0;
  // The network inputs (flipped and colour-jittered when augmenting).
  std::vector<float> target;                // [N,3,H,W]: frame t
  std::vector<std::vector<float>> sources;  // per source, [N,3,H,W], in the dataset's order (KITTI raw: t-1, t+1)
  std::vector<float> stereo;                // [N,3,H,W]: the other camera at t (empty unless options.stereo)
  // With keep_unjittered: the same images without the colour jitter (flip and resize applied).
  std::vector<float> target_plain;
  std::vector<std::vector<float>> sources_plain;
  std::vector<float> stereo_plain;
  std::vector<float> intrinsics;            // [N,4]: fx, fy, cx, cy at H x W (pixel centres at integers)
  // [N]: x (metres) of the stereo camera's centre in the target camera's frame: +baseline when
  // the stereo image is the right camera's. A flip mirrors the images and swaps the cameras, so
  // the flipped right image is the target and stays a "left" image: +baseline again.
  std::vector<float> stereo_tx;
  std::vector<uint8_t> flipped;             // [N]
  std::vector<size_t> indices;              // [N] dataset indices
  std::vector<std::string> ids;             // [N] sample ids
  uint64_t epoch = 0;                       // epoch the samples come from
};

struct LoaderStats {
  size_t batches = 0, samples = 0;
  double wait_seconds = 0;  // time next() spent waiting for the threads (device idle for data)
};

class Loader {
 public:
  Loader(std::shared_ptr<const Dataset> dataset, LoaderOptions options, LoaderState start = {});
  ~Loader();
  Loader(const Loader&) = delete;
  Loader& operator=(const Loader&) = delete;

  // The next batch; false when `epochs` are exhausted. Throws the Error of a sample that
  // failed to load (without skip_bad); the loader then stays failed.
  bool next(Batch& out);
  // The state after the last batch next() returned: save it with a checkpoint. Sharded: the
  // start of the global batch after the last one next() served from (the same on every shard).
  LoaderState state() const;
  // Samples per epoch and the epoch's order (the dataset indices in the order served).
  size_t epoch_size() const { return dataset_->size(); }
  std::vector<size_t> epoch_order(uint64_t epoch) const;
  const SkipLog& skipped() const { return skipped_; }  // skipped at load time (skip_bad)
  LoaderStats stats() const;
  const LoaderOptions& options() const { return options_; }

 private:
  struct Prepared;
  Prepared prepare(uint64_t ticket) const;
  uint64_t ticket_epoch(uint64_t ticket) const;
  uint64_t ticket_position(uint64_t ticket) const;
  bool ticket_valid(uint64_t ticket) const;
  bool sharded() const { return options_.shards > 1; }
  void worker();
  std::shared_ptr<const std::vector<size_t>> order_for(uint64_t epoch) const;

  std::shared_ptr<const Dataset> dataset_;
  LoaderOptions options_;
  int num_sources_ = 0;
  uint64_t base_ = 0;      // start.epoch * N + start.position: ticket 0's absolute position
  // Sharded: ticket t is served sample t of this shard; base_ counts global batches instead.
  uint64_t global_size_ = 0, per_epoch_ = 0, served_ = 0;  // samples of a global batch, global batches per epoch, samples served of each
  uint64_t consumed_ = 0;  // tickets consumed by next() (after the last returned batch)

  // Worker side.
  mutable std::mutex mutex_;
  std::condition_variable work_cv_, done_cv_;
  uint64_t next_ticket_ = 0;  // next ticket a worker claims
  uint64_t reading_ = 0;      // next ticket next() reads (>= consumed_ inside a batch)
  bool stop_ = false;
  int started_ = 0;  // workers past their priority change (the constructor waits for all)
  std::map<uint64_t, std::unique_ptr<Prepared>> done_;
  std::vector<std::thread> threads_;
  mutable std::mutex order_mutex_;
  mutable std::map<uint64_t, std::shared_ptr<const std::vector<size_t>>> orders_;

  std::string failed_;  // sticky failure
  SkipLog skipped_;
  LoaderStats stats_;
};

}  // namespace epc::data
