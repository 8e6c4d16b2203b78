#pragma once
// The gradients of one optimizer step: summed over the step's micro-batches and the run's
// ranks on the host, in one fixed order, and their mean written back into the trained set's
// gradient buckets for Adam (docs/training.md, "Data-parallel training"):
//   rank r:    G_r = ((g_r,0 + g_r,1) + ...) + g_r,K-1   micro-batches in order (add_in_place)
//   all ranks: G = ((G_0 + G_1) + ...) + G_N-1           ranks in order (sum_in_rank_order)
//   Adam reads G / (N K)                                 (divide_in_place)
// So N ranks with K = 1 and one rank with K = N over the same micro-batches give bitwise the
// same gradients. With N = K = 1 nothing is read or written: the buckets keep what backward
// wrote, the single-process step as it always was.
#include <cstdint>
#include <vector>

#include "dist/communicator.hpp"
#include "engine/parameters.hpp"

namespace epc::train {

class GradientSync {
 public:
  GradientSync(ParameterSet& params, dist::Communicator& comm, int micro_batches);
  bool active() const { return parts_ > 1; }
  // After each micro-batch's backward: its gradient buckets folded into the step's sum.
  void add_micro_batch();
  // After the last micro-batch: the sum over ranks, bucket by bucket in a fixed order, then the
  // mean, uploaded into the gradient buckets.
  void finish_step();
  uint64_t bytes() const;  // gradient bytes each rank sums over the ranks per step
  // Seconds spent in the last step: inside the ranks' sum (MPI), and on the rest (download,
  // folds, mean, upload).
  double allreduce_seconds() const { return allreduce_s_; }
  double host_seconds() const { return host_s_; }

 private:
  ParameterSet& params_;
  dist::Communicator& comm_;
  int micro_batches_;
  int parts_;  // ranks x micro-batches
  int added_ = 0;
  std::vector<std::vector<float>> sum_;  // per bucket
  double allreduce_s_ = 0, host_s_ = 0;
};

}  // namespace epc::train
