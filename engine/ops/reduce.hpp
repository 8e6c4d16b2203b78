#pragma once
// Deterministic reductions of a whole tensor to one value: a fixed assignment of elements to
// partial sums and a fixed summation order, so replays give the same bits.
#include <string>

#include "engine/graph.hpp"

namespace epc::ops {

Tensor sum(Graph& g, const Tensor& x);   // shape {1}
Tensor mean(Graph& g, const Tensor& x);  // shape {1}
// Mean over H and W of each (n, c) plane of x [N,C,H,W] -> [N,C,1,1] (global average pooling).
Tensor mean_spatial(Graph& g, const Tensor& x);

namespace detail {
// The second pass of a split reduction (shaders/sum_splits.comp), recorded as `op`: out[i] (=,
// +=) the sum over s = 0 .. splits - 1, in order, of part[s * count + i], count = out.numel().
void sum_splits(Graph& g, const std::string& op, const Tensor& part, uint32_t splits, const Tensor& out,
                bool accumulate);
}  // namespace detail

}  // namespace epc::ops
