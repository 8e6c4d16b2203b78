#pragma once
// Winograd F(MxM, 3x3) for the stride-1 3x3 convolutions: forward and input gradient in four
// passes (weight transform, input transform, batched product, output transform), the weight
// gradient in four (input and output-gradient transforms, the product summed over the tiles,
// the weight-space transform). They do 2.25x (M = 2) or 4x (M = 4) fewer multiply-adds than the
// direct kernels, at the price of the transformed tensors' memory traffic and a different
// rounding (docs/kernels.md, Winograd).
#include <cstdint>

#include "engine/graph.hpp"

namespace epc::ops::detail {

// One stride-1, dilation-1 3x3 pass: src [N, IN, H, W] -> dst [N, OUT, OH, OW].
struct WinogradPass {
  uint32_t N, IN, H, W, OUT, OH, OW;
  int32_t PH, PW;
  bool transposed;   // the input gradient of a conv2d (weights [IN = OC, OUT = C, 3, 3] turned)
  uint32_t flags;    // ConvPush flags: bias, accumulate, activation
  float slope;
};

// The tile size M (2 or 4) for this pass, or 0 for the direct kernels: by default F(4x4) on the
// lanes8 variant where it measured faster (planes of 32x64 and more, 24 channels and more on
// both sides; docs/kernels.md, Winograd); EPC_CONV_WINOGRAD=0 never, =2 or =4 on every stride-1
// 3x3 pass. 0 also where a transformed tensor would not fit one texel or storage binding.
uint32_t winograd_tile(Context& ctx, const WinogradPass& p);

// Returns the transformed input U (the weight gradient can read it instead of transforming again).
Tensor record_winograd(Graph& g, const WinogradPass& p, uint32_t m, const Tensor& src, const Tensor& w,
                       const Tensor& bias, const Tensor& dst, const char* op, double flops);

// The same for the weight gradient of the forward pass p (not transposed): 0 for the direct
// kernels. Taken by default where it measured faster (docs/kernels.md, Winograd weight gradient).
uint32_t winograd_weight_tile(Context& ctx, const WinogradPass& p);

// dw (=, +=) the weight gradient of forward pass p from dy and x; u: the forward's U for tile m
// when it kept one (undefined: transformed here).
void record_winograd_weight_grad(Graph& g, const WinogradPass& p, uint32_t m, const Tensor& dy, const Tensor& x,
                                 Tensor u, const Tensor& dw, bool accumulate, const char* op, double flops);

}  // namespace epc::ops::detail
