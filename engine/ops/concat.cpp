#include "engine/ops/concat.hpp"

#include "engine/context.hpp"
#include "engine/kernel.hpp"
#include "engine/ops/elementwise.hpp"
#include "engine/ops/op_common.hpp"

namespace epc::ops {
namespace {

using detail::div_up;
using detail::u32;

struct CopyPush { uint32_t HW, src_C, src_c0, dst_C, dst_c0, accumulate; };  // P of shaders/channel_copy.comp
static_assert(sizeof(CopyPush) == 24);

// Copies `count` channels of src (from src_c0) into dst (at dst_c0).
void copy_channels(Graph& g, const char* op, const Tensor& src, int64_t src_c0, const Tensor& dst, int64_t dst_c0,
                   int64_t count, bool accumulate) {
  const auto& s = src.shape();
  CopyPush push{uint32_t(s[2] * s[3]), uint32_t(s[1]), uint32_t(src_c0), uint32_t(dst.shape()[1]), uint32_t(dst_c0),
                accumulate};
  const Kernel& k = g.ctx().kernels().get("channel_copy", 2);
  const double bytes = double(s[0] * count * s[2] * s[3]) * 4.0;
  g.rec().dispatch(op, k, {{src, Access::Read}, {dst, Access::ReadWrite}}, push,
                   {div_up(div_up(push.HW, detail::kChunk), detail::kLocal), uint32_t(count), uint32_t(s[0])},
                   {0, (2.0 + accumulate) * bytes});
}

// dst[n, dst_c0 + c] = src[n, src_c0 + c] for c < count as one buffer copy per image: a
// memcpy on CPU devices, the copy engine's path elsewhere; ~5x faster than channel_copy on
// lavapipe, whose per-lane buffer accesses are loops.
void copy_channels_by_transfer(Graph& g, const char* op, const Tensor& src, int64_t src_c0, const Tensor& dst,
                               int64_t dst_c0, int64_t count) {
  const auto& s = src.shape();
  const VkDeviceSize plane = VkDeviceSize(s[2] * s[3]) * sizeof(float), bytes = plane * VkDeviceSize(count);
  for (int64_t n = 0; n < s[0]; ++n)
    g.rec().copy(op, src, plane * VkDeviceSize(n * s[1] + src_c0), dst,
                 plane * VkDeviceSize(n * dst.shape()[1] + dst_c0), bytes);
}

}  // namespace

Tensor concat_channels(Graph& g, const std::vector<Tensor>& inputs) {
  Graph::OpScope scope(g, "concat_channels");
  if (inputs.empty()) throw Error("concat_channels: no inputs");
  int64_t channels = 0;
  for (const Tensor& t : inputs) {
    detail::require_defined("concat_channels", "an input", t);
    const auto& s = t.shape(), &s0 = inputs[0].shape();
    if (s.rank() != 4 || s[0] != s0[0] || s[2] != s0[2] || s[3] != s0[3])
      throw Error("concat_channels: inputs must be [N,C,H,W] with equal N, H, W; got " + s0.str() + " and " + s.str());
    channels += s[1];
  }
  const auto& s0 = inputs[0].shape();
  u32(s0[0] * channels * s0[2] * s0[3], "concat_channels");
  g.ctx().kernels().get("channel_copy", 2);  // fetched before anything is recorded
  Tensor y = g.alloc(Shape{s0[0], channels, s0[2], s0[3]}, "concat");
  int64_t at = 0;
  std::vector<int64_t> offsets;
  for (const Tensor& t : inputs) {
    offsets.push_back(at);
    copy_channels_by_transfer(g, "concat_channels", t, 0, y, at, t.shape()[1]);
    at += t.shape()[1];
  }
  bool any = false;
  for (const Tensor& t : inputs) any |= t.requires_grad();
  if (any) {
    g.record_backward("concat_channels", {y}, [=](Graph& gg) {
      Tensor dy = gg.grad(y);
      for (size_t i = 0; i < inputs.size(); ++i) {
        if (!inputs[i].requires_grad()) continue;
        GradTarget dx = gg.grad_target(inputs[i]);
        if (dx.accumulate)
          copy_channels(gg, "concat_channels_bwd", dy, offsets[i], dx.grad, 0, inputs[i].shape()[1], true);
        else
          copy_channels_by_transfer(gg, "concat_channels_bwd", dy, offsets[i], dx.grad, 0, inputs[i].shape()[1]);
      }
    });
  }
  return y;
}

Tensor slice_channels(Graph& g, const Tensor& x, int64_t first, int64_t count) {
  Graph::OpScope scope(g, "slice_channels");
  detail::require_defined("slice_channels", "input", x);
  const auto& s = x.shape();
  if (s.rank() != 4) throw Error("slice_channels: input must be [N,C,H,W], got " + s.str());
  if (first < 0 || count <= 0 || first + count > s[1])
    throw Error("slice_channels: channels [" + std::to_string(first) + ", " + std::to_string(first + count) +
                ") outside input " + s.str());
  g.ctx().kernels().get("channel_copy", 2);
  Tensor y = g.alloc(Shape{s[0], count, s[2], s[3]}, "slice(" + x.name() + ")");
  copy_channels_by_transfer(g, "slice_channels", x, first, y, 0, count);
  if (g.needs_grad({x})) {
    g.record_backward("slice_channels", {y}, [=](Graph& gg) {
      GradTarget dx = gg.grad_target(x);
      if (!dx.accumulate) fill(gg, dx.grad, 0.0f);  // the channels outside the slice get zero
      copy_channels(gg, "slice_channels_bwd", gg.grad(y), 0, dx.grad, first, count, /*accumulate=*/true);
    });
  }
  return y;
}

Tensor slice_batch(Graph& g, const Tensor& x, int64_t first, int64_t count) {
  Graph::OpScope scope(g, "slice_batch");
  detail::require_defined("slice_batch", "input", x);
  const Shape& s = x.shape();
  if (first < 0 || count <= 0 || first + count > s[0])
    throw Error("slice_batch: elements [" + std::to_string(first) + ", " + std::to_string(first + count) +
                ") outside input '" + x.name() + "' " + s.str());
  std::vector<int64_t> dims = s.dims();
  const int64_t per = s.numel() / s[0];
  if ((first * per) % 4 != 0)
    throw Error("slice_batch: element " + std::to_string(first) + " of '" + x.name() + "' " + s.str() +
                " does not start 16-byte aligned (" + std::to_string(per) + " floats per element)");
  dims[0] = count;
  const Shape out(dims);
  detail::unary_bwd_kernel(g.ctx(), Unary::Affine);  // copy_or_add's
  Tensor y = Tensor::view(x, first * per, out, "slice_batch(" + x.name() + ")");
  if (g.needs_grad({x})) {
    g.record_backward("slice_batch", {y}, [=](Graph& gg) {
      GradTarget dx = gg.grad_target(x);
      if (!dx.accumulate && count != s[0]) fill(gg, dx.grad, 0.0f);  // the elements outside the slice get zero
      const Tensor part = Tensor::view(dx.grad, first * per, out, "slice_batch_grad");
      detail::copy_or_add(gg, "slice_batch_bwd", gg.grad(y), part, dx.accumulate || count != s[0]);
    });
  }
  return y;
}

}  // namespace epc::ops
