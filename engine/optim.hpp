#pragma once
// Adam (Kingma & Ba 2015) over every bucket of a ParameterSet: one dispatch per bucket.
#include <cstdint>
#include <vector>

#include "engine/parameters.hpp"

namespace epc {

class Graph;

struct AdamOptions {
  float lr = 1e-3f;
  float beta1 = 0.9f, beta2 = 0.999f, eps = 1e-8f;
  float weight_decay = 0.0f;
  bool decoupled_weight_decay = false;  // false: L2 added to the gradient (PyTorch Adam); true: AdamW
};

class Adam {
 public:
  Adam(ParameterSet& params, AdamOptions options = {});

  // Appends the update to g: after backward, or into a graph of its own that runs after the
  // one that wrote the gradients (the trainer sums gradients over ranks in between). Before
  // each run of g the step count advances and the bias corrections of that step are written
  // for the kernel.
  void record_step(Graph& g);

  uint64_t step() const { return step_; }
  void set_step(uint64_t s) { step_ = s; }  // resume
  float lr() const { return options_.lr; }
  void set_lr(float lr) { options_.lr = lr; }  // takes effect at the next run
  // The first (which = 0) or second (which = 1) moment of one parameter (a view).
  Tensor moment(int which, const Tensor& param) const;

 private:
  ParameterSet& params_;
  AdamOptions options_;
  std::vector<Tensor> m_, v_;
  uint64_t step_ = 0;
};

}  // namespace epc
