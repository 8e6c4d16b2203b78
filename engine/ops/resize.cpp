#include "engine/ops/resize.hpp"

#include <cmath>

#include "engine/context.hpp"
#include "engine/kernel.hpp"
#include "engine/ops/op_common.hpp"
#include "engine/ops/tensor_io.hpp"

namespace epc::ops {
namespace {

using detail::div_up;
using detail::u32;

struct ResizePush {  // ResizePush of shaders/common/resize.glsl
  uint32_t planes, H, W, H2, W2;
  float sh, sw;
  uint32_t accumulate, runs;
};
static_assert(sizeof(ResizePush) == 36);

enum Mode : uint32_t { kBilinear = 0, kNearest = 1 };

struct ResizeSpec {  // shaders/resize.comp
  Mode mode = kBilinear;
  bool vec4 = false;  // W2 % 4 == 0: vec4 stores
  std::vector<uint32_t> constants() const { return spec_words(mode, vec4); }
};
struct ResizeBwdSpec {  // shaders/resize_bwd.comp
  Mode mode = kBilinear;
  std::vector<uint32_t> constants() const { return spec_words(mode); }
};

Tensor resize(Graph& g, const Tensor& x, int64_t H2, int64_t W2, Mode mode) {
  const char* op = mode == kBilinear ? "resize_bilinear" : "resize_nearest";
  Graph::OpScope scope(g, op);
  detail::require_defined(op, "input", x);
  const Shape& s = x.shape();
  if (s.rank() != 4)
    throw Error(std::string(op) + ": input must be [N,C,H,W]; got " + s.str() + " (to " + std::to_string(H2) + "x" +
                std::to_string(W2) + ")");
  if (H2 < 1 || W2 < 1)
    throw Error(std::string(op) + ": output size " + std::to_string(H2) + "x" + std::to_string(W2) +
                " must be at least 1x1 (input " + s.str() + ")");
  const Shape out{s[0], s[1], H2, W2};
  u32(out.numel(), op);
  u32(x.numel(), op);
  ResizePush push{};
  push.planes = u32(s[0] * s[1], op);
  push.H = u32(s[2], op);
  push.W = u32(s[3], op);
  push.H2 = u32(H2, op);
  push.W2 = u32(W2, op);
  // PyTorch: compute_scales_value<float>: static_cast<float>(input_size) / output_size.
  push.sh = float(s[2]) / float(H2);
  push.sw = float(s[3]) / float(W2);
  push.runs = div_up(W2, 4);
  // The backward gathers, per run of 4 inputs, over the outputs that read each: about 2f + 3
  // rows and columns for an upsampling by f (f + 3 nearest): refuse what would pass the loop
  // budget (op_common.hpp, kMaxLoopIterations).
  const double fy = double(H2) / double(s[2]), fx = double(W2) / double(s[3]), taps_f = mode == kBilinear ? 2.0 : 1.0;
  if (g.needs_grad({x}) && 4.0 * (taps_f * std::ceil(fy) + 4.0) * (taps_f * std::ceil(fx) + 5.0) > double(detail::kMaxLoopIterations))
    throw Error(std::string(op) + ": the gradient of an upsampling from " + s.str() + " to " + std::to_string(H2) + "x" +
                std::to_string(W2) + " is more than one invocation may loop over on every device; resize in steps");
  const bool texel = detail::texel_inputs(g.ctx(), {x});
  const Kernel& fwd = detail::io_kernel(g.ctx(), "resize", 2, texel, {0}, ResizeSpec{.mode = mode, .vec4 = W2 % 4 == 0});
  Tensor y = g.alloc(out, std::string(op) + "(" + x.name() + ")");
  const double taps = mode == kBilinear ? 4.0 : 1.0;
  g.rec().dispatch(op, fwd, {detail::io_input(x, texel), {y, Access::Write}}, push,
                   detail::grid(int64_t(push.runs) * push.planes * push.H2),
                   {3.0 * taps * double(out.numel()), double(x.bytes() + y.bytes())});
  if (g.needs_grad({x})) {
    g.record_backward(op, {y}, [=](Graph& gg) {
      GradTarget dx = gg.grad_target(x);
      ResizePush bp = push;
      bp.accumulate = dx.accumulate;
      bp.runs = div_up(push.W, 4);
      const Tensor dy = gg.grad(y);
      const bool tb = detail::texel_inputs(gg.ctx(), {dy});
      const Kernel& k = detail::io_kernel(gg.ctx(), "resize_bwd", 2, tb, {0}, ResizeBwdSpec{.mode = mode});
      gg.rec().dispatch(std::string(op) + "_bwd", k,
                        {detail::io_input(dy, tb), {dx.grad, dx.accumulate ? Access::ReadWrite : Access::Write}}, bp,
                        detail::grid(int64_t(bp.runs) * bp.planes * bp.H),
                        {2.0 * taps * double(out.numel()), double(y.bytes() + (1 + dx.accumulate) * x.bytes())});
    });
  }
  return y;
}

}  // namespace

Tensor resize_bilinear(Graph& g, const Tensor& x, int64_t H2, int64_t W2) { return resize(g, x, H2, W2, kBilinear); }
Tensor resize_nearest(Graph& g, const Tensor& x, int64_t H2, int64_t W2) { return resize(g, x, H2, W2, kNearest); }

}  // namespace epc::ops
