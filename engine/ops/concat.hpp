#pragma once
// Channel concatenation and slicing of NCHW tensors (skip connections, PWC-Net's dense
// estimator, splitting two-channel outputs).
#include <vector>

#include "engine/graph.hpp"

namespace epc::ops {

// Inputs [N,Ci,H,W] with equal N, H, W -> [N, sum Ci, H, W].
Tensor concat_channels(Graph& g, const std::vector<Tensor>& inputs);
// Channels [first, first + count) of x [N,C,H,W].
Tensor slice_channels(Graph& g, const Tensor& x, int64_t first, int64_t count);
// Batch elements [first, first + count) of x [N,...] (any rank): a view, no copy, so that two
// inputs stacked along N (both flow directions, target and source depth) go through a network
// as one batch and split afterwards. The gradient fills that part of x's gradient (zeroing the
// rest when it is the first to arrive). The start must be 16-byte aligned (first * numel of
// one element a multiple of 4 floats).
Tensor slice_batch(Graph& g, const Tensor& x, int64_t first, int64_t count);

}  // namespace epc::ops
