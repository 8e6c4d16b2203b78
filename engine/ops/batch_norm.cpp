#include "engine/ops/batch_norm.hpp"

#include <algorithm>

#include "engine/context.hpp"
#include "engine/kernel.hpp"
#include "engine/kernel_variant.hpp"
#include "engine/ops/op_common.hpp"
#include "engine/ops/tensor_io.hpp"

namespace epc::ops {
namespace {

using detail::div_up;
using detail::u32;

struct BnPush {  // BnPush of shaders/common/batch_norm.glsl
  uint32_t N, C, HW, Q, L;
  float momentum, eps;
  uint32_t flags;
};
static_assert(sizeof(BnPush) == 32);
// Bits of BnPush::flags: accumulate into dx, dgamma, dbeta; (batch_norm_small_bwd) write dx.
constexpr uint32_t kAccDx = 1, kAccGamma = 2, kAccBeta = 4, kWantDx = 8;
// Training channels of at most this many values (N*H*W) on lanes8 devices go to the one-dispatch
// kernels, batch_norm_small*.comp: one 8-lane workgroup per channel (each lane at most 2,048
// loop iterations per pass, far from the loop limit).
constexpr uint64_t kSmallChannelValues = 16384;

struct BnApplySpec {  // shaders/batch_norm.comp
  bool relu = false;  // RELU: y = relu(batch norm)
  std::vector<uint32_t> constants() const { return spec_words(relu); }
};
struct BnBwdReduceSpec {  // shaders/batch_norm_bwd_reduce.comp
  bool relu = false;
  std::vector<uint32_t> constants() const { return spec_words(relu); }
};
struct BnBwdDataSpec {  // shaders/batch_norm_bwd_data.comp
  bool training = true, relu = false;
  std::vector<uint32_t> constants() const { return spec_words(training, relu); }
};

// The gradient target of t, or (a gradient nobody asked for) a scratch tensor of its shape.
GradTarget grad_or_scratch(Graph& g, const Tensor& t, const char* scratch) {
  return t.requires_grad() ? g.grad_target(t) : GradTarget{g.alloc(t.shape(), scratch), false};
}

// batch_norm_small_bwd.comp: dgamma, dbeta and (where x needs it) dx in one dispatch.
void record_small_backward(Graph& g, const Tensor& x, const Tensor& dy, const Tensor& y, const Tensor& stats,
                           const BatchNorm2d& bn, bool relu, bool texel, BnPush push) {
  const GradTarget dgamma = grad_or_scratch(g, bn.gamma, "dgamma.scratch");
  const GradTarget dbeta = grad_or_scratch(g, bn.beta, "dbeta.scratch");
  // Without a wanted dx the kernel writes none: a 4-float placeholder holds the binding.
  const GradTarget dx = x.requires_grad() ? g.grad_target(x) : GradTarget{g.alloc(Shape{4}, "dx.unused"), false};
  push.flags = (dgamma.accumulate ? kAccGamma : 0) | (dbeta.accumulate ? kAccBeta : 0) |
               (x.requires_grad() ? kWantDx : 0) | (dx.accumulate ? kAccDx : 0);
  const Kernel& k = detail::io_kernel(g.ctx(), "batch_norm_small_bwd", 8, texel, {0, 1, 7}, BnApplySpec{.relu = relu});
  const double n = double(x.numel());
  g.rec().dispatch("batch_norm2d_bwd", k,
                   {detail::io_input(x, texel), detail::io_input(dy, texel), {stats, Access::Read},
                    {bn.gamma, Access::Read}, {dgamma.grad, dgamma.accumulate ? Access::ReadWrite : Access::Write},
                    {dbeta.grad, dbeta.accumulate ? Access::ReadWrite : Access::Write},
                    {dx.grad, dx.accumulate ? Access::ReadWrite : Access::Write}, detail::io_input(relu ? y : dy, texel)},
                   push, {push.C, 1, 1}, {10 * n, (x.requires_grad() ? 5.0 + dx.accumulate : 2.0) * double(x.bytes())});
}

void check_vector(const Tensor& t, int64_t c, const char* what, const Tensor& x) {
  if (!t.defined()) throw Error(std::string("batch_norm2d: ") + what + " is undefined");
  if (t.shape() != Shape{c})
    throw Error(std::string("batch_norm2d: ") + what + " '" + t.name() + "' " + t.shape().str() + " does not match " +
                std::to_string(c) + " channels of input " + x.shape().str());
}

}  // namespace

Tensor batch_norm2d(Graph& g, const Tensor& x, const BatchNorm2d& bn, bool training, bool relu) {
  Graph::OpScope scope(g, "batch_norm2d");
  detail::require_defined("batch_norm2d", "input", x);
  if (x.shape().rank() != 4) throw Error("batch_norm2d: input must be [N,C,H,W], got " + x.shape().str());
  const int64_t C = x.shape()[1];
  check_vector(bn.gamma, C, "gamma", x);
  check_vector(bn.beta, C, "beta", x);
  check_vector(bn.running_mean, C, "running_mean", x);
  check_vector(bn.running_var, C, "running_var", x);
  if (!(bn.eps > 0) || !(bn.momentum >= 0 && bn.momentum <= 1))
    throw Error("batch_norm2d: need eps > 0 and 0 <= momentum <= 1");
  u32(x.numel(), "batch_norm2d");
  BnPush push{};
  push.N = uint32_t(x.shape()[0]);
  push.C = uint32_t(C);
  push.HW = uint32_t(x.shape()[2] * x.shape()[3]);
  if (training && push.N * push.HW < 2)
    throw Error("batch_norm2d: training needs more than one value per channel, got input " + x.shape().str());
  // Enough chunks to occupy the device, each at least 64 values long.
  push.Q = std::clamp<uint32_t>(div_up(1024, int64_t(push.C) * push.N), 1, div_up(push.HW, 64));
  push.L = div_up(push.HW, push.Q);
  push.momentum = bn.momentum;
  push.eps = bn.eps;
  const uint32_t chunks = push.C * push.N * push.Q;
  const std::array<uint32_t, 3> plane_grid{div_up(div_up(push.HW, detail::kChunk), detail::kLocal), push.C, push.N};

  // x (and in the backward dy and y) through texel buffers where they fit (tensor_io.hpp).
  const bool texel = detail::texel_inputs(g.ctx(), {x});
  KernelCache& kc = g.ctx().kernels();
  // Small channels: one dispatch forward, one backward (EPC_BN_CHUNKED=1 keeps the three-pass
  // kernels everywhere, for A/B runs and tests). Only the taken path's pipelines are created.
  const bool small = training && g.ctx().kernel_variant() == KernelVariant::Lanes8 &&
                     uint64_t(push.N) * push.HW <= kSmallChannelValues && !detail::env_flag("EPC_BN_CHUNKED");
  const Kernel* k_small = nullptr;
  const Kernel *k_stats = nullptr, *k_final = nullptr, *k_apply = nullptr;
  if (small) {
    k_small = &detail::io_kernel(g.ctx(), "batch_norm_small", 7, texel, {0}, BnApplySpec{.relu = relu});
  } else {
    if (training) k_stats = &detail::io_kernel(g.ctx(), "batch_norm_stats", 2, texel, {0});
    // Training: the batch statistics and the running update; inference: the running averages.
    k_final = training ? &kc.get("batch_norm_finalize", 4) : &kc.get("batch_norm_running", 3);
    k_apply = &detail::io_kernel(g.ctx(), "batch_norm", 5, texel, {0}, BnApplySpec{.relu = relu});
  }

  Tensor stats = g.alloc(Shape{C, 2}, "batch_norm2d.stats");
  Tensor y = g.alloc(x.shape(), std::string(relu ? "relu(batch_norm2d(" : "batch_norm2d(") + x.name() + (relu ? "))" : ")"));
  const double n = double(x.numel());
  if (small) {
    g.rec().dispatch("batch_norm2d", *k_small,
                     {detail::io_input(x, texel), {bn.running_mean, Access::ReadWrite},
                      {bn.running_var, Access::ReadWrite}, {stats, Access::Write}, {bn.gamma, Access::Read},
                      {bn.beta, Access::Read}, {y, Access::Write}},
                     push, {push.C, 1, 1}, {5 * n, 3 * double(x.bytes())});
  } else if (training) {
    Tensor part = g.alloc(Shape{int64_t(chunks), 3}, "batch_norm2d.partials");
    g.rec().dispatch("batch_norm2d", *k_stats, {detail::io_input(x, texel), {part, Access::Write}}, push,
                     detail::grid(chunks), {3 * n, 2 * double(x.bytes())});
    g.rec().dispatch("batch_norm2d", *k_final,
                     {{part, Access::Read}, {bn.running_mean, Access::ReadWrite}, {bn.running_var, Access::ReadWrite},
                      {stats, Access::Write}},
                     push, detail::grid(C), {10.0 * double(chunks), 12.0 * double(chunks)});
  } else {
    g.rec().dispatch("batch_norm2d", *k_final,
                     {{bn.running_mean, Access::Read}, {bn.running_var, Access::Read}, {stats, Access::Write}},
                     push, detail::grid(C), {2.0 * double(C), 16.0 * double(C)});
  }
  if (!small)
    g.rec().dispatch("batch_norm2d", *k_apply,
                     {detail::io_input(x, texel), {stats, Access::Read}, {bn.gamma, Access::Read},
                      {bn.beta, Access::Read}, {y, Access::Write}},
                     push, plane_grid, {2 * n, 2 * double(x.bytes())});

  if (g.needs_grad({x, bn.gamma, bn.beta})) {
    g.record_backward("batch_norm2d", {y}, [=](Graph& gg) {
      Tensor dy = gg.grad(y);
      const bool tb = detail::texel_inputs(gg.ctx(), {x, dy, y});
      if (small) {
        record_small_backward(gg, x, dy, y, stats, bn, relu, tb, push);
        return;
      }
      const Kernel& k_bwd_reduce =
          detail::io_kernel(gg.ctx(), "batch_norm_bwd_reduce", 5, tb, {0, 1, 4}, BnBwdReduceSpec{.relu = relu});
      const Kernel& k_bwd_data = detail::io_kernel(gg.ctx(), "batch_norm_bwd_data", 7, tb, {0, 1, 6},
                                                   BnBwdDataSpec{.training = training, .relu = relu});
      Tensor part = gg.alloc(Shape{int64_t(chunks), 2}, "batch_norm2d.bwd_partials");
      Tensor coef = gg.alloc(Shape{C, 2}, "batch_norm2d.bwd_coef");
      gg.rec().dispatch("batch_norm2d_bwd", k_bwd_reduce,
                        {detail::io_input(x, tb), detail::io_input(dy, tb), {stats, Access::Read},
                         {part, Access::Write}, detail::io_input(relu ? y : dy, tb)},
                        push,
                        detail::grid(chunks), {4 * n, 2 * double(x.bytes())});
      BnPush bp = push;
      const GradTarget dgamma = grad_or_scratch(gg, bn.gamma, "dgamma.scratch");
      const GradTarget dbeta = grad_or_scratch(gg, bn.beta, "dbeta.scratch");
      bp.flags = (dgamma.accumulate ? kAccGamma : 0) | (dbeta.accumulate ? kAccBeta : 0);
      gg.rec().dispatch("batch_norm2d_bwd", gg.ctx().kernels().get("batch_norm_bwd_params", 4),
                        {{part, Access::Read},
                         {dgamma.grad, dgamma.accumulate ? Access::ReadWrite : Access::Write},
                         {dbeta.grad, dbeta.accumulate ? Access::ReadWrite : Access::Write},
                         {coef, Access::Write}},
                        bp, detail::grid(C), {2.0 * double(chunks), 8.0 * double(chunks)});
      if (x.requires_grad()) {
        GradTarget dx = gg.grad_target(x);
        bp.flags = dx.accumulate ? kAccDx : 0;
        gg.rec().dispatch("batch_norm2d_bwd", k_bwd_data,
                          {detail::io_input(x, tb), detail::io_input(dy, tb), {stats, Access::Read},
                           {bn.gamma, Access::Read}, {coef, Access::Read},
                           {dx.grad, dx.accumulate ? Access::ReadWrite : Access::Write},
                           detail::io_input(relu ? y : dy, tb)},
                          bp, plane_grid, {6 * n, (3.0 + dx.accumulate) * double(x.bytes())});
      }
    });
  }
  return y;
}

}  // namespace epc::ops
