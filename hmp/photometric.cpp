// ssim_loss_map and photometric_map: one fused forward dispatch (shaders/ssim.comp) and one
// gather dispatch per input gradient (shaders/ssim_bwd.comp). Formulas: hmp/photometric.hpp.
#include "hmp/photometric.hpp"

#include <cmath>

#include "engine/context.hpp"
#include "engine/kernel.hpp"
#include "engine/ops/op_common.hpp"
#include "engine/ops/tensor_io.hpp"
#include "hmp/losses.hpp"

namespace epc::hmp {
namespace {

using loss_detail::fail;
using ops::detail::describe;
using ops::detail::io_input;
using ops::detail::io_kernel;
using ops::detail::texel_inputs;

// MODE of ssim.comp and ssim_bwd.comp.
enum SsimMode : uint32_t { kSsimLoss = 0, kPhotometric = 1 };

struct SsimSpec {  // shaders/ssim.comp
  SsimMode mode = kSsimLoss;
  bool store = false;  // STORE: write the sensitivities the backward reads
  bool vec = false;    // VEC: W % 4 == 0
  std::vector<uint32_t> constants() const { return spec_words(mode, store, vec); }
};
struct SsimBwdSpec {  // shaders/ssim_bwd.comp
  uint32_t wrt = 0;  // WRT: 0 x (target), 1 y (synth)
  SsimMode mode = kSsimLoss;
  bool vec = false;
  std::vector<uint32_t> constants() const { return spec_words(wrt, mode, vec); }
};
struct SsimPush { uint32_t N, C, H, W; float beta; };  // P of ssim.comp
static_assert(sizeof(SsimPush) == 20);
struct SsimBwdPush { uint32_t N, C, H, W; float scale, l1; uint32_t accumulate; };  // P of ssim_bwd.comp
static_assert(sizeof(SsimBwdPush) == 28);

Tensor ssim_op(Graph& g, const Tensor& x, const Tensor& y, bool photometric, float beta, const char* op) {
  Graph::OpScope scope(g, op);
  const loss_detail::Dims d = loss_detail::dims4(x, op, photometric ? "target" : "x");
  loss_detail::dims4(y, op, photometric ? "synth" : "y");
  ops::detail::require_same_shape(op, x, y);
  if (d.h < 2 || d.w < 2) fail(op, describe(x) + ": H and W must be at least 2 (reflection padding)");
  if (photometric && !(beta >= 0.0f && std::isfinite(beta)))
    fail(op, "beta must be finite and >= 0, got " + std::to_string(beta));
  const SsimMode mode = photometric ? kPhotometric : kSsimLoss;
  const bool vec = d.w % 4 == 0;
  const bool grad = g.needs_grad({x, y});
  // The images (and in the backward the sensitivities and dy) through texel buffers where they
  // fit (engine/ops/tensor_io.hpp).
  const bool texel = texel_inputs(g.ctx(), {x, y});
  const Kernel& k = io_kernel(g.ctx(), "ssim", 4, texel, {0, 1}, SsimSpec{.mode = mode, .store = grad, .vec = vec});
  const Shape out_shape = photometric ? Shape{int64_t(d.n), 1, int64_t(d.h), int64_t(d.w)} : x.shape();
  Tensor out = g.alloc(out_shape, std::string(op) + "(" + x.name() + ", " + y.name() + ")");
  Tensor sens = grad ? g.alloc(Shape{4, int64_t(d.n * d.c), int64_t(d.h), int64_t(d.w)}, std::string(op) + ".sens")
                     : loss_detail::unused_binding(g);
  ops::detail::u32(int64_t(sens.numel()), op);
  const SsimPush push{d.n, d.c, d.h, d.w, beta};
  const uint32_t rows = loss_detail::kSsimRows;
  const auto fwd_groups = loss_detail::block_grid(g, photometric ? d.n : uint64_t(d.n) * d.c, d.h, d.w, rows, op);
  const auto bwd_groups = loss_detail::block_grid(g, uint64_t(d.n) * d.c, d.h, d.w, rows, op);
  const double px = double(d.numel());
  // ~40 flops per channel-pixel for the windows and the SSIM; bytes: both images, the map
  // and (when training) the four sensitivity planes.
  g.rec().dispatch(op, k,
                   {io_input(x, texel), io_input(y, texel), {out, Access::Write},
                    {sens, Access::Write}},
                   push, fwd_groups,
                   {45.0 * px, double(x.bytes() + y.bytes() + out.bytes()) + (grad ? double(sens.bytes()) : 0.0)});
  if (grad) {
    g.record_backward(op, {out}, [=](Graph& gg) {
      for (uint32_t wrt = 0; wrt < 2; ++wrt) {
        const Tensor& t = wrt == 0 ? x : y;
        if (!t.requires_grad()) continue;
        GradTarget dt = gg.grad_target(t);
        const Tensor dy = gg.grad(out);
        const bool tb = texel_inputs(gg.ctx(), {x, y, sens, dy});
        const Kernel& kb = io_kernel(gg.ctx(), "ssim_bwd", 5, tb, {0, 1, 2, 3},
                                     SsimBwdSpec{.wrt = wrt, .mode = mode, .vec = vec});
        const SsimBwdPush bp{d.n, d.c, d.h, d.w, photometric ? beta / float(d.c) : 1.0f,
                             photometric ? 1.0f / float(d.c) : 0.0f, dt.accumulate};
        gg.rec().dispatch(std::string(op) + "_bwd", kb,
                          {io_input(x, tb), io_input(y, tb), io_input(sens, tb),
                           io_input(dy, tb), {dt.grad, dt.accumulate ? Access::ReadWrite : Access::Write}},
                          bp, bwd_groups,
                          {30.0 * px, double(x.bytes() + y.bytes() + dy.bytes() + t.bytes() * (1 + dt.accumulate)) +
                                          0.75 * double(sens.bytes())});
      }
    });
  }
  return out;
}

}  // namespace

Tensor ssim_loss_map(Graph& g, const Tensor& x, const Tensor& y) { return ssim_op(g, x, y, false, 0.0f, "ssim_loss_map"); }

Tensor photometric_map(Graph& g, const Tensor& target, const Tensor& synth, float beta) {
  return ssim_op(g, target, synth, true, beta, "photometric_map");
}

}  // namespace epc::hmp
