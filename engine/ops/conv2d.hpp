#pragma once
// 2-D convolution (cross-correlation, as in PyTorch) of NCHW input with OIHW weights.
#include "engine/graph.hpp"

namespace epc::ops {

struct Conv2dParams {
  int stride_h = 1, stride_w = 1;
  int pad_h = 0, pad_w = 0;
  int dilation_h = 1, dilation_w = 1;

  static Conv2dParams square(int stride, int pad, int dilation = 1) {
    return {stride, stride, pad, pad, dilation, dilation};
  }
};

// Output shape of conv2d, or an Error naming the shapes when they do not fit.
Shape conv2d_output_shape(const Shape& x, const Shape& w, const Conv2dParams& p);

// y = conv(x, w) + b; x [N,C,H,W], w [OC,C,KH,KW], b [OC] or undefined.
Tensor conv2d(Graph& g, const Tensor& x, const Tensor& w, const Tensor& b, const Conv2dParams& p);
// leaky_relu(conv2d(x, w, b), negative_slope) with the activation in the convolution's
// epilogue: the bits of the two ops, without the intermediate tensor and its pass.
Tensor conv2d_leaky_relu(Graph& g, const Tensor& x, const Tensor& w, const Tensor& b, const Conv2dParams& p,
                         float negative_slope);
// relu(conv2d(x, w, b)) in the same way (the inference form of conv + batch norm + relu, with
// the batch norm folded into w and b: nets/fold.hpp).
Tensor conv2d_relu(Graph& g, const Tensor& x, const Tensor& w, const Tensor& b, const Conv2dParams& p);

namespace detail {

// One pass of conv2d recorded on its own, without autograd: for the benchmarks, which time
// one direction, and the tests, which drive each kernel variant. Shapes are those of the
// convolution (x [N,C,H,W], w [OC,C,KH,KW]); the pass reads
//   Forward:        x, w, b (optional)  -> out = y
//   BackwardData:   dy, w               -> out = dx
//   BackwardWeight: dy, x               -> out = dw
//   BackwardBias:   dy                  -> out = db
// and writes `out`, or adds to it with accumulate (any pass). The kernels are those of the
// context's kernel variant (Context::kernel_variant(); tests switch it, EPC_KERNELS forces it).
enum class Conv2dPass { Forward, BackwardData, BackwardWeight, BackwardBias };
struct Conv2dPassArgs {
  Tensor x, w, b, dy, out;
  bool accumulate = false;
};
void conv2d_pass(Graph& g, Conv2dPass pass, const Shape& x, const Shape& w, const Conv2dParams& p,
                 const Conv2dPassArgs& args);
// The kernel conv2d records for this pass and shape under ctx's kernel variant, with its
// tile: "direct q2 r4 p16 sg4" (lanes8), "tiled bm64 bn128 bk8 t8x8" (tiled) or "generic";
// backward weight adds " splitsN" (split-K). For tests and benchmark labels.
std::string conv2d_variant(Context& ctx, Conv2dPass pass, const Shape& x, const Shape& w, const Conv2dParams& p);

}  // namespace detail

}  // namespace epc::ops
