#include "engine/ops/conv_transpose2d.hpp"

#include "engine/ops/elementwise.hpp"
#include "engine/ops/op_common.hpp"

namespace epc::ops {
namespace {

using detail::Conv2dPass;

std::string desc(const Shape& x, const Shape& w, const ConvTranspose2dParams& p) {
  return "input " + x.str() + ", weight " + w.str() + ", stride " + std::to_string(p.stride_h) + "x" +
         std::to_string(p.stride_w) + ", padding " + std::to_string(p.pad_h) + "x" + std::to_string(p.pad_w) +
         ", output padding " + std::to_string(p.output_pad_h) + "x" + std::to_string(p.output_pad_w) + ", dilation " +
         std::to_string(p.dilation_h) + "x" + std::to_string(p.dilation_w);
}

Conv2dParams as_conv(const ConvTranspose2dParams& p) {
  return {p.stride_h, p.stride_w, p.pad_h, p.pad_w, p.dilation_h, p.dilation_w};
}

}  // namespace

Shape conv_transpose2d_output_shape(const Shape& x, const Shape& w, const ConvTranspose2dParams& p) {
  if (x.rank() != 4 || w.rank() != 4)
    throw Error("conv_transpose2d: input must be [N,Cin,H,W] and weight [Cin,Cout,KH,KW]; got " + desc(x, w, p));
  if (x[1] != w[0])
    throw Error("conv_transpose2d: input has " + std::to_string(x[1]) + " channels but weight expects " +
                std::to_string(w[0]) + " (" + desc(x, w, p) + ")");
  if (p.stride_h < 1 || p.stride_w < 1 || p.dilation_h < 1 || p.dilation_w < 1 || p.pad_h < 0 || p.pad_w < 0 ||
      p.output_pad_h < 0 || p.output_pad_w < 0 ||
      (p.output_pad_h >= p.stride_h && p.output_pad_h >= p.dilation_h) ||
      (p.output_pad_w >= p.stride_w && p.output_pad_w >= p.dilation_w))
    throw Error("conv_transpose2d: need stride, dilation >= 1, padding >= 0 and output padding smaller than stride or "
                "dilation (" + desc(x, w, p) + ")");
  const int64_t h = (x[2] - 1) * p.stride_h - 2 * p.pad_h + int64_t(p.dilation_h) * (w[2] - 1) + p.output_pad_h + 1;
  const int64_t wd = (x[3] - 1) * p.stride_w - 2 * p.pad_w + int64_t(p.dilation_w) * (w[3] - 1) + p.output_pad_w + 1;
  if (x.numel() == 0 || w.numel() == 0 || h < 1 || wd < 1)
    throw Error("conv_transpose2d: empty output (" + desc(x, w, p) + ")");
  return Shape{x[0], w[1], h, wd};
}

Tensor conv_transpose2d(Graph& g, const Tensor& x, const Tensor& w, const Tensor& b, const ConvTranspose2dParams& p) {
  Graph::OpScope scope(g, "conv_transpose2d");
  detail::require_defined("conv_transpose2d", "input", x);
  detail::require_defined("conv_transpose2d", "weight", w);
  const Shape out = conv_transpose2d_output_shape(x.shape(), w.shape(), p);
  if (b.defined() && (b.shape().rank() != 1 || b.shape()[0] != out[1]))
    throw Error("conv_transpose2d: bias " + b.shape().str() + " does not match " + std::to_string(out[1]) +
                " output channels (weight " + w.shape().str() + ")");
  const Conv2dParams cp = as_conv(p);
  // The equivalent conv2d maps `out` to x's size; check it does before recording.
  if (conv2d_output_shape(out, w.shape(), cp) != x.shape())
    throw Error("conv_transpose2d: inconsistent sizes (" + desc(x.shape(), w.shape(), p) + ")");

  Tensor y = g.alloc(out, "conv_transpose2d(" + x.name() + ")");
  detail::conv2d_pass(g, Conv2dPass::BackwardData, out, w.shape(), cp, {Tensor(), w, Tensor(), x, y, false});
  if (g.needs_grad({x, w})) {
    g.record_backward("conv_transpose2d", {y}, [=](Graph& gg) {
      Tensor dy = gg.grad(y);
      if (x.requires_grad()) {
        GradTarget dx = gg.grad_target(x);
        // conv2d's forward pass writes; to add, go through a temporary.
        Tensor target = dx.accumulate ? gg.alloc(x.shape(), "conv_transpose2d.dx") : dx.grad;
        detail::conv2d_pass(gg, Conv2dPass::Forward, out, w.shape(), cp, {dy, w, Tensor(), Tensor(), target, false});
        if (dx.accumulate) detail::copy_or_add(gg, "conv_transpose2d_bwd", target, dx.grad, true);
      }
      if (w.requires_grad()) {
        GradTarget dw = gg.grad_target(w);
        detail::conv2d_pass(gg, Conv2dPass::BackwardWeight, out, w.shape(), cp,
                            {dy, Tensor(), Tensor(), x, dw.grad, dw.accumulate});
      }
    });
  }
  if (!b.defined()) return y;
  return add(g, y, reshape(g, b, Shape{1, out[1], 1, 1}));
}

}  // namespace epc::ops
