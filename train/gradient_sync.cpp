#include "train/gradient_sync.hpp"

#include <algorithm>
#include <chrono>
#include <span>

#include "engine/context.hpp"
#include "engine/error.hpp"

namespace epc::train {
namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

}  // namespace

GradientSync::GradientSync(ParameterSet& params, dist::Communicator& comm, int micro_batches)
    : params_(params), comm_(comm), micro_batches_(micro_batches), parts_(comm.size() * micro_batches) {
  if (micro_batches < 1) throw Error("GradientSync: need at least one micro-batch per step");
  sum_.resize(params.buckets().size());
}

void GradientSync::add_micro_batch() {
  if (!active()) return;
  if (added_ == micro_batches_) throw Error("GradientSync: more micro-batches than the step has");
  const auto t0 = Clock::now();
  if (added_ == 0) allreduce_s_ = host_s_ = 0;
  const auto& buckets = params_.buckets();
  for (size_t b = 0; b < buckets.size(); ++b) {
    const Tensor& grads = buckets[b].grads;
    if (const float* mapped = grads.host_ptr()) {  // host-mapped memory: read in place, into a kept buffer
      const std::span<const float> g(mapped, size_t(buckets[b].floats));
      if (added_ == 0) sum_[b].assign(g.begin(), g.end());
      else dist::add_in_place(sum_[b], g);
      continue;
    }
    std::vector<float> g = grads.download(params_.ctx());  // staged, as on a discrete GPU
    if (added_ == 0) sum_[b] = std::move(g);
    else dist::add_in_place(sum_[b], g);
  }
  ++added_;
  host_s_ += since(t0);
}

void GradientSync::finish_step() {
  if (!active()) return;
  if (added_ != micro_batches_)
    throw Error("GradientSync: " + std::to_string(added_) + " of " + std::to_string(micro_batches_) +
                " micro-batches added");
  const auto& buckets = params_.buckets();
  for (size_t b = 0; b < buckets.size(); ++b) {
    const auto t0 = Clock::now();
    comm_.sum_in_rank_order(sum_[b]);
    allreduce_s_ += since(t0);
    const auto t1 = Clock::now();
    dist::divide_in_place(sum_[b], float(parts_));
    if (float* mapped = buckets[b].grads.host_ptr()) std::copy(sum_[b].begin(), sum_[b].end(), mapped);
    else buckets[b].grads.upload(params_.ctx(), sum_[b]);
    host_s_ += since(t1);
  }
  added_ = 0;
}

uint64_t GradientSync::bytes() const {
  uint64_t n = 0;
  for (const Bucket& b : params_.buckets()) n += uint64_t(b.floats) * sizeof(float);
  return n;
}

}  // namespace epc::train
