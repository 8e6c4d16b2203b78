#pragma once
// Batch normalisation over (N, H, W) per channel of an NCHW tensor (Ioffe & Szegedy 2015),
// with PyTorch's conventions: biased variance for normalising, unbiased for the running
// average, running = (1 - momentum) * running + momentum * batch.
#include "engine/graph.hpp"

namespace epc::ops {

struct BatchNorm2d {
  Tensor gamma, beta;                  // [C] learnable
  Tensor running_mean, running_var;    // [C] state (ParameterSet::add_state)
  float momentum = 0.1f;
  float eps = 1e-5f;
};

// training: normalise with the batch statistics and update the running averages (every
// replay of the graph); otherwise normalise with the running averages.
// relu: y = relu(batch_norm(x)) in the same pass, bitwise what ops::relu of the unfused output
// gives, forward and backward (the relu gradient masks dy inside the batch-norm backward), with
// neither the intermediate tensor nor the two extra passes over it.
Tensor batch_norm2d(Graph& g, const Tensor& x, const BatchNorm2d& bn, bool training, bool relu = false);

}  // namespace epc::ops
