#pragma once
// Batch norm folded into the convolution in front of it, for inference, where batch norm uses
// its running statistics: bn(conv(x, w)) = conv(x, w * s) + (beta - mean * s) per output
// channel, with s = gamma / sqrt(running_var + eps). The folded network is the same network
// built with `batch_norm = false` (each such conv gets a bias and no batch norm; its ReLU runs
// in the conv's epilogue): one dispatch per layer instead of three.
#include "engine/ops/batch_norm.hpp"
#include "engine/parameters.hpp"

namespace epc::nets {

// Fills `folded` (materialized; the parameters of a network built with batch_norm = false)
// from `trained` (the same network with batch norm): a conv "P.conv" or "P.upconv" whose block
// has "P.bn.*" in `trained` gets the folded weight and bias (computed in double); every other
// tensor is copied. Error naming a tensor of `folded` that `trained` lacks or has in another
// shape. Folding changes outputs by float rounding only (nets/test_fold.cpp).
void fold_batch_norm(Context& ctx, const ParameterSet& trained, ParameterSet& folded,
                     float eps = ops::BatchNorm2d{}.eps);

}  // namespace epc::nets
