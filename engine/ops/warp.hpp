#pragma once
// Bilinear sampling: grid_sample at absolute pixel coordinates and flow_warp (backward
// warping by a flow field), with zero padding and an optional validity mask.
#include "engine/graph.hpp"

namespace epc::ops {

// Samples image [N,C,H,W] at coords [N,2,Ho,Wo] (channel 0 = x, 1 = y, absolute pixels, pixel
// centres at integers) -> [N,C,Ho,Wo]. Taps outside the image read 0. When valid is given it
// receives a new [N,1,Ho,Wo] tensor (no gradient): 1 where the sample's support lies inside the
// image, i.e. 0 <= x <= W-1 and 0 <= y <= H-1 (every tap with non-zero weight inside), else 0.
// A non-finite coordinate samples 0, is invalid and gets (and passes on) zero gradient.
// Gradients: image (64-bit fixed point, bitwise deterministic, see below) and
// coords.
Tensor grid_sample(Graph& g, const Tensor& image, const Tensor& coords, Tensor* valid = nullptr);

// Samples image [N,C,H,W] at p + flow(p) for every pixel p = (x, y) of the output:
// flow [N,2,H,W] (channel 0 = u along x, 1 = v along y) -> [N,C,H,W]. Same semantics as
// grid_sample with coords = p + flow; gradients for image and flow.
Tensor flow_warp(Graph& g, const Tensor& image, const Tensor& flow, Tensor* valid = nullptr);

// Image-gradient fixed point: the contributions dy * w are rounded to integers at the scale
// 2^e with e chosen per backward pass from max|dy| so that one contribution is below 2^30 in
// magnitude (2^29 <= max|dy| * 2^e < 2^30; e at most 126), and summed exactly in 64-bit
// two's complement, so the sum does not depend on the order. Under the lanes8 kernel variant
// computed as a gather: the inverse tap lists (which output pixels sample each image pixel,
// with their weights) are built once per backward from the coordinates, then each image pixel
// sums its list over all channels in registers. Where the lists' 32-bit indices would overflow
// (or with EPC_WARP_SCATTER=1), and always under the tiled and generic variants (GPUs, where
// integer atomics are cheap), the same sums are made by scattering with up to two 32-bit
// atomics per contribution (10x slower on lavapipe). See docs/kernels.md, "Flow ops
// performance" and "GPU kernels: correlation and warp".
constexpr int kGridSampleContributionBits = 30;

}  // namespace epc::ops
