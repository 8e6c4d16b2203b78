#include "data/loader.hpp"

#include <algorithm>
#include <chrono>
#include <cstring>

#ifdef __linux__
#include <sys/resource.h>
#include <unistd.h>
#endif

#include "data/random.hpp"
#include "engine/error.hpp"

namespace epc::data {

struct Loader::Prepared {
  bool ok = false;
  std::string error;
  uint64_t epoch = 0, position = 0;
  size_t index = 0;
  std::string id;
  PlanarImage target;
  std::vector<PlanarImage> sources;
  std::optional<PlanarImage> stereo;
  PlanarImage target_plain;
  std::vector<PlanarImage> sources_plain;
  std::optional<PlanarImage> stereo_plain;
  std::array<float, 4> K{};
  float tx = 0;
  bool flipped = false;
};

namespace {
// The calling thread's nice value to `nice` (Linux: per thread). Best effort: a refusal leaves
// the thread as it was.
void lower_priority(int nice) {
#ifdef __linux__
  if (nice > 0) (void)setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), nice);
#else
  (void)nice;
#endif
}

constexpr uint64_t kOrderSalt = 0x6f72646572ull;     // "order"
constexpr uint64_t kAugmentSalt = 0x6175676d656eull;  // "augmen"
}  // namespace

Loader::Loader(std::shared_ptr<const Dataset> dataset, LoaderOptions options, LoaderState start)
    : dataset_(std::move(dataset)), options_(std::move(options)) {
  if (!dataset_) throw Error("Loader: no dataset");
  const size_t n = dataset_->size();
  if (n == 0) throw Error("Loader: dataset '" + dataset_->name() + "' has no samples");
  if (options_.batch_size < 1) throw Error("Loader: batch_size must be >= 1");
  if (options_.width < 1 || options_.height < 1)
    throw Error("Loader: training size " + std::to_string(options_.width) + "x" + std::to_string(options_.height));
  if (options_.threads < 0) throw Error("Loader: threads must be >= 0");
  if (options_.prefetch_batches < 1) throw Error("Loader: prefetch_batches must be >= 1");
  if (options_.thread_nice < 0 || options_.thread_nice > 19)
    throw Error("Loader: thread_nice must be in [0, 19], not " + std::to_string(options_.thread_nice));
  num_sources_ = options_.sources < 0 ? dataset_->num_sources() : options_.sources;
  if (num_sources_ > dataset_->num_sources())
    throw Error("Loader: " + std::to_string(num_sources_) + " sources asked for, dataset '" + dataset_->name() +
                "' has " + std::to_string(dataset_->num_sources()) + " per sample");
  if (options_.stereo && !dataset_->has_stereo())
    throw Error("Loader: stereo batches asked for, but dataset '" + dataset_->name() +
                "' has no stereo image for every sample");
  const Augmentation& a = options_.augmentation;
  for (double p : {a.flip_probability, a.color_probability})
    if (!(p >= 0.0 && p <= 1.0)) throw Error("Loader: augmentation probability not in [0, 1]");
  for (double x : {a.brightness, a.contrast, a.saturation})
    if (!(x >= 0.0 && x < 1.0)) throw Error("Loader: brightness/contrast/saturation jitter must be in [0, 1)");
  if (!(a.hue >= 0.0 && a.hue <= 0.5)) throw Error("Loader: hue jitter must be in [0, 0.5]");
  if (start.position >= n)
    throw Error("Loader: start position " + std::to_string(start.position) + " beyond the epoch of " +
                std::to_string(n) + " samples");
  base_ = start.epoch * uint64_t(n) + start.position;
  if (options_.shards < 1 || options_.shard_begin < 0 || options_.shard_end <= options_.shard_begin ||
      options_.shard_end > options_.shards)
    throw Error("Loader: shards [" + std::to_string(options_.shard_begin) + ", " + std::to_string(options_.shard_end) +
                ") of " + std::to_string(options_.shards) + " is not a range of shards");
  if (sharded()) {
    if (!options_.drop_last || options_.skip_bad)
      throw Error("Loader: sharded batches need drop_last and no skip_bad (every shard must see its own slice)");
    global_size_ = uint64_t(options_.batch_size) * uint64_t(options_.shards);
    per_epoch_ = uint64_t(n) / global_size_;
    served_ = uint64_t(options_.batch_size) * uint64_t(options_.shard_end - options_.shard_begin);
    if (per_epoch_ == 0)
      throw Error("Loader: a global batch of " + std::to_string(global_size_) + " samples (" +
                  std::to_string(options_.shards) + " x " + std::to_string(options_.batch_size) +
                  ") is larger than the epoch of " + std::to_string(n) + " samples");
    if (start.position % global_size_ != 0 && start.position < per_epoch_ * global_size_)
      throw Error("Loader: start position " + std::to_string(start.position) +
                  " is not at the start of a global batch of " + std::to_string(global_size_) + " samples");
    base_ = start.epoch * per_epoch_ + std::min(per_epoch_, (start.position + global_size_ - 1) / global_size_);
  }
  for (int i = 0; i < options_.threads; ++i) threads_.emplace_back([this] { worker(); });
  std::unique_lock lk(mutex_);
  done_cv_.wait(lk, [&] { return started_ == options_.threads; });
}

Loader::~Loader() {
  {
    std::lock_guard lk(mutex_);
    stop_ = true;
  }
  work_cv_.notify_all();
  for (std::thread& t : threads_) t.join();
}

uint64_t Loader::ticket_epoch(uint64_t ticket) const {
  if (sharded()) return (base_ + ticket / served_) / per_epoch_;
  return (base_ + ticket) / uint64_t(dataset_->size());
}
uint64_t Loader::ticket_position(uint64_t ticket) const {
  if (sharded())
    return (base_ + ticket / served_) % per_epoch_ * global_size_ +
           uint64_t(options_.shard_begin) * uint64_t(options_.batch_size) + ticket % served_;
  return (base_ + ticket) % uint64_t(dataset_->size());
}
bool Loader::ticket_valid(uint64_t ticket) const {
  return options_.epochs == 0 || ticket_epoch(ticket) < options_.epochs;
}

std::shared_ptr<const std::vector<size_t>> Loader::order_for(uint64_t epoch) const {
  const uint64_t key = options_.shuffle ? epoch : 0;
  std::lock_guard lk(order_mutex_);
  auto it = orders_.find(key);
  if (it != orders_.end()) return it->second;
  const size_t n = dataset_->size();
  std::shared_ptr<const std::vector<size_t>> order;
  if (options_.shuffle) {
    order = std::make_shared<const std::vector<size_t>>(seeded_permutation(n, mix_seed(options_.seed, epoch, kOrderSalt)));
  } else {
    std::vector<size_t> id(n);
    for (size_t i = 0; i < n; ++i) id[i] = i;
    order = std::make_shared<const std::vector<size_t>>(std::move(id));
  }
  // Keep few epochs: the threads work at most one epoch boundary ahead of the consumer.
  while (orders_.size() >= 3) orders_.erase(orders_.begin());
  orders_[key] = order;
  return order;
}

std::vector<size_t> Loader::epoch_order(uint64_t epoch) const { return *order_for(epoch); }

Loader::Prepared Loader::prepare(uint64_t ticket) const {
  Prepared p;
  p.epoch = ticket_epoch(ticket);
  p.position = ticket_position(ticket);
  try {
    p.index = (*order_for(p.epoch))[size_t(p.position)];
    p.id = dataset_->sample_id(p.index);
    // All randomness of this sample, drawn in a fixed sequence whatever is enabled.
    Rng rng(mix_seed(options_.seed, mix_seed(p.epoch, p.position), kAugmentSalt));
    const Augmentation& a = options_.augmentation;
    const double u_flip = rng.uniform(), u_color = rng.uniform();
    ColorJitter jitter;
    jitter.brightness = float(rng.uniform(1.0 - a.brightness, 1.0 + a.brightness));
    jitter.contrast = float(rng.uniform(1.0 - a.contrast, 1.0 + a.contrast));
    jitter.saturation = float(rng.uniform(1.0 - a.saturation, 1.0 + a.saturation));
    jitter.hue = float(rng.uniform(-a.hue, a.hue));
    const bool flip = options_.augment && u_flip < a.flip_probability;
    const bool color = options_.augment && u_color < a.color_probability;
    const bool swap = flip && options_.stereo;

    Sample s = dataset_->load(p.index, swap);
    p.id = s.id;
    if (int(s.sources.size()) < num_sources_)
      throw Error("sample " + s.id + " has " + std::to_string(s.sources.size()) + " source frames, the loader needs " +
                  std::to_string(num_sources_));
    if (options_.stereo && !s.stereo) throw Error("sample " + s.id + " has no stereo image");
    if (options_.stereo && !(s.baseline > 0)) throw Error("sample " + s.id + " has a stereo image but no known baseline");
    if (!s.intrinsics && options_.require_intrinsics)
      throw Error("sample " + s.id + " has no intrinsics (give them to the dataset, or set require_intrinsics = false)");

    const int W = options_.width, H = options_.height;
    Intrinsics K{};
    if (s.intrinsics) K = scale_intrinsics(*s.intrinsics, s.target.width, s.target.height, W, H);
    p.target = resize_to_planar(s.target, W, H);
    for (int k = 0; k < num_sources_; ++k) p.sources.push_back(resize_to_planar(s.sources[size_t(k)], W, H));
    if (options_.stereo) p.stereo = resize_to_planar(*s.stereo, W, H);
    float tx = float(double(s.stereo_side) * s.baseline);
    if (flip) {
      flip_horizontal(p.target);
      for (PlanarImage& im : p.sources) flip_horizontal(im);
      if (p.stereo) flip_horizontal(*p.stereo);
      if (s.intrinsics) K = flip_intrinsics(K, W);
      tx = -tx;  // mirroring negates x; with the swap this restores the unswapped sign
    }
    if (options_.keep_unjittered) {
      p.target_plain = p.target;
      p.sources_plain = p.sources;
      p.stereo_plain = p.stereo;
    }
    if (color) {
      apply_color_jitter(p.target, jitter);
      for (PlanarImage& im : p.sources) apply_color_jitter(im, jitter);
      if (p.stereo) apply_color_jitter(*p.stereo, jitter);
    }
    p.K = {float(K.fx), float(K.fy), float(K.cx), float(K.cy)};
    p.tx = options_.stereo ? tx : 0.0f;
    p.flipped = flip;
    p.ok = true;
  } catch (const std::exception& e) {
    p.ok = false;
    p.error = e.what();
    if (p.error.find(p.id) == std::string::npos && !p.id.empty()) p.error = "sample " + p.id + ": " + p.error;
  }
  // Free the images of a failed sample early.
  if (!p.ok) {
    p.target = {};
    p.sources.clear();
    p.stereo.reset();
  }
  return p;
}

void Loader::worker() {
  lower_priority(options_.thread_nice);
  const uint64_t capacity = uint64_t(options_.prefetch_batches) * uint64_t(options_.batch_size);
  std::unique_lock lk(mutex_);
  ++started_;
  done_cv_.notify_all();
  for (;;) {
    work_cv_.wait(lk, [&] { return stop_ || (next_ticket_ < reading_ + capacity && ticket_valid(next_ticket_)); });
    if (stop_) return;
    const uint64_t t = next_ticket_++;
    lk.unlock();
    auto prepared = std::make_unique<Prepared>(prepare(t));
    lk.lock();
    done_[t] = std::move(prepared);
    done_cv_.notify_all();
  }
}

bool Loader::next(Batch& out) {
  if (!failed_.empty()) throw Error(failed_);
  using clock = std::chrono::steady_clock;
  const size_t B = size_t(options_.batch_size);
  std::vector<std::unique_ptr<Prepared>> got;
  uint64_t t = consumed_;
  uint64_t epoch = 0;
  for (;;) {
    if (got.size() == B) break;
    if (!ticket_valid(t)) {
      if (got.empty() || options_.drop_last) {
        consumed_ = t;
        return false;
      }
      break;
    }
    const uint64_t e = ticket_epoch(t);
    if (!got.empty() && e != epoch) {
      if (!options_.drop_last) break;  // short last batch of the epoch
      got.clear();                     // dropped; the next epoch starts a new batch
    }
    std::unique_ptr<Prepared> p;
    const auto w0 = clock::now();
    if (threads_.empty()) {
      p = std::make_unique<Prepared>(prepare(t));
    } else {
      std::unique_lock lk(mutex_);
      if (reading_ < t + 1) {
        reading_ = t + 1;
        work_cv_.notify_all();
      }
      done_cv_.wait(lk, [&] { return done_.count(t) != 0; });
      p = std::move(done_[t]);
      done_.erase(t);
    }
    stats_.wait_seconds += std::chrono::duration<double>(clock::now() - w0).count();
    ++t;
    if (!p->ok) {
      if (options_.skip_bad) {
        skipped_.add(p->error);
        continue;
      }
      failed_ = p->error;
      throw Error(failed_);
    }
    epoch = e;
    got.push_back(std::move(p));
  }
  consumed_ = t;

  const int n = int(got.size());
  const size_t plane = size_t(3) * size_t(options_.width) * size_t(options_.height);
  out.n = n;
  out.width = options_.width;
  out.height = options_.height;
  out.epoch = epoch;
  auto pack = [&](std::vector<float>& dst, auto&& image_of) {
    dst.resize(size_t(n) * plane);
    for (int i = 0; i < n; ++i) {
      const PlanarImage& im = image_of(*got[size_t(i)]);
      std::memcpy(dst.data() + size_t(i) * plane, im.data.data(), plane * sizeof(float));
    }
  };
  pack(out.target, [](const Prepared& p) -> const PlanarImage& { return p.target; });
  out.sources.resize(size_t(num_sources_));
  for (int k = 0; k < num_sources_; ++k)
    pack(out.sources[size_t(k)], [k](const Prepared& p) -> const PlanarImage& { return p.sources[size_t(k)]; });
  if (options_.stereo)
    pack(out.stereo, [](const Prepared& p) -> const PlanarImage& { return *p.stereo; });
  else
    out.stereo.clear();
  if (options_.keep_unjittered) {
    pack(out.target_plain, [](const Prepared& p) -> const PlanarImage& { return p.target_plain; });
    out.sources_plain.resize(size_t(num_sources_));
    for (int k = 0; k < num_sources_; ++k)
      pack(out.sources_plain[size_t(k)],
           [k](const Prepared& p) -> const PlanarImage& { return p.sources_plain[size_t(k)]; });
    if (options_.stereo)
      pack(out.stereo_plain, [](const Prepared& p) -> const PlanarImage& { return *p.stereo_plain; });
    else
      out.stereo_plain.clear();
  } else {
    out.target_plain.clear();
    out.sources_plain.clear();
    out.stereo_plain.clear();
  }
  out.intrinsics.resize(size_t(n) * 4);
  out.stereo_tx.resize(size_t(n));
  out.flipped.resize(size_t(n));
  out.indices.resize(size_t(n));
  out.ids.resize(size_t(n));
  for (int i = 0; i < n; ++i) {
    const Prepared& p = *got[size_t(i)];
    std::copy(p.K.begin(), p.K.end(), out.intrinsics.begin() + 4 * i);
    out.stereo_tx[size_t(i)] = p.tx;
    out.flipped[size_t(i)] = p.flipped ? 1 : 0;
    out.indices[size_t(i)] = p.index;
    out.ids[size_t(i)] = p.id;
  }
  stats_.batches += 1;
  stats_.samples += size_t(n);
  return true;
}

LoaderState Loader::state() const {
  if (sharded()) {
    const uint64_t global = base_ + (consumed_ + served_ - 1) / served_;
    return {global / per_epoch_, global % per_epoch_ * global_size_};
  }
  const uint64_t abs = base_ + consumed_;
  const uint64_t n = uint64_t(dataset_->size());
  return {abs / n, abs % n};
}

LoaderStats Loader::stats() const { return stats_; }

}  // namespace epc::data
