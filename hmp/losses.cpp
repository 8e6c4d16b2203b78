// masked_mean, neg_log_one_minus and the helpers shared by the loss ops.
#include "hmp/losses.hpp"

#include <algorithm>
#include <cmath>

#include "engine/context.hpp"
#include "engine/error.hpp"
#include "engine/kernel.hpp"
#include "engine/ops/op_common.hpp"
#include "engine/ops/tensor_io.hpp"

namespace epc::hmp {
namespace loss_detail {

using ops::detail::describe;

void fail(const char* op, const std::string& what) { throw Error(std::string(op) + ": " + what); }

Dims dims4(const Tensor& t, const char* op, const char* what) {
  if (!t.defined()) fail(op, std::string(what) + " is undefined");
  if (t.shape().rank() != 4) fail(op, std::string(what) + " " + describe(t) + " must be [N,C,H,W] (rank 4)");
  const auto d = t.shape().dims();
  ops::detail::u32(t.numel(), op);
  return Dims{uint32_t(d[0]), uint32_t(d[1]), uint32_t(d[2]), uint32_t(d[3])};
}

Tensor unused_binding(Graph& g) { return g.alloc(Shape{4}, "unused"); }

namespace {
std::array<uint32_t, 3> grid_8x8(Graph& g, uint64_t planes, uint64_t columns, uint32_t h, const char* op) {
  const auto& lim = g.ctx().limits().maxComputeWorkGroupCount;
  const std::array<uint64_t, 3> groups{(columns + 7) / 8, (uint64_t(h) + 7) / 8, planes};
  for (int i = 0; i < 3; ++i)
    if (groups[size_t(i)] == 0 || groups[size_t(i)] > lim[i])
      fail(op, "grid of " + std::to_string(groups[0]) + " x " + std::to_string(groups[1]) + " x " +
                   std::to_string(groups[2]) + " workgroups exceeds the device limit");
  return {uint32_t(groups[0]), uint32_t(groups[1]), uint32_t(groups[2])};
}
}  // namespace

std::array<uint32_t, 3> run_grid(Graph& g, uint64_t planes, uint32_t h, uint32_t w, const char* op) {
  return grid_8x8(g, planes, runs_per_row(w), h, op);
}

std::array<uint32_t, 3> block_grid(Graph& g, uint64_t planes, uint32_t h, uint32_t w, uint32_t rows, const char* op) {
  return grid_8x8(g, planes, runs_per_row(w), (h + rows - 1) / rows, op);
}

std::array<uint32_t, 3> pixel_grid(Graph& g, uint64_t planes, uint32_t h, uint32_t w, const char* op) {
  return grid_8x8(g, planes, w, h, op);
}

}  // namespace loss_detail

namespace {

using loss_detail::fail;
using ops::detail::describe;
using ops::detail::io_input;
using ops::detail::io_kernel;
using ops::detail::texel_inputs;

struct MaskedMeanSpec {  // shaders/masked_mean.comp
  bool bcast = false;  // BCAST: an [N,1,H,W] mask for an [N,C,H,W] input
  bool vec = false;    // VEC: chunks and (broadcast) planes are multiples of 4
  std::vector<uint32_t> constants() const { return spec_words(bcast, vec); }
};
struct MaskedMeanBwdSpec {  // shaders/masked_mean_bwd.comp
  uint32_t wrt = 0;  // WRT: 0 the input, 1 the mask
  bool bcast = false;
  std::vector<uint32_t> constants() const { return spec_words(wrt, bcast); }
};
struct MaskedMeanPush { uint32_t n, parts, chunk, chw, hw, reps; };  // P of masked_mean.comp
static_assert(sizeof(MaskedMeanPush) == 24);
struct MaskedMeanFinalPush { uint32_t parts; float eps; };  // P of masked_mean_final.comp
static_assert(sizeof(MaskedMeanFinalPush) == 8);
struct MaskedMeanBwdPush { uint32_t n, chw, hw, reps; float eps; uint32_t accumulate; };  // P of masked_mean_bwd.comp
static_assert(sizeof(MaskedMeanBwdPush) == 24);
struct NegLogPush { uint32_t n; float hi; };  // P of neg_log.comp
static_assert(sizeof(NegLogPush) == 8);
struct NegLogBwdPush { uint32_t n; float hi; uint32_t accumulate; };  // P of neg_log_bwd.comp
static_assert(sizeof(NegLogBwdPush) == 12);

}  // namespace

Tensor masked_mean(Graph& g, const Tensor& x, const Tensor& mask, float eps) {
  const char* op = "masked_mean";
  Graph::OpScope scope(g, op);
  ops::detail::require_defined(op, "input", x);
  ops::detail::require_defined(op, "mask", mask);
  if (!(eps > 0.0f) || !std::isfinite(eps)) fail(op, "eps must be positive and finite, got " + std::to_string(eps));
  bool bcast = false;
  uint32_t reps = 1, chw = 1, hw = 1;
  if (mask.shape() != x.shape()) {
    const Shape& xs = x.shape();
    const Shape& ms = mask.shape();
    if (xs.rank() != 4 || ms.rank() != 4 || ms[0] != xs[0] || ms[1] != 1 || ms[2] != xs[2] || ms[3] != xs[3])
      fail(op, "mask " + describe(mask) + " does not fit input " + describe(x) +
                   " (same shape, or [N,1,H,W] for an [N,C,H,W] input)");
    bcast = true;
    reps = uint32_t(xs[1]);
    hw = uint32_t(xs[2] * xs[3]);
    chw = reps * hw;
  }
  const uint32_t n = ops::detail::u32(x.numel(), op);
  const int64_t chunk = (int64_t(ops::detail::div_up(n, std::min<int64_t>(2048, n))) + 15) / 16 * 16;
  const uint32_t parts = ops::detail::div_up(n, chunk);
  const bool texel = texel_inputs(g.ctx(), {x, mask});
  const Kernel& k1 = io_kernel(g.ctx(), "masked_mean", 3, texel, {0, 1},
                               MaskedMeanSpec{.bcast = bcast, .vec = !bcast || hw % 4 == 0});
  const Kernel& k2 = g.ctx().kernels().get("masked_mean_final", 3);
  Tensor part = g.alloc(Shape{int64_t(parts), 2}, "masked_mean.partial");
  Tensor aux = g.alloc(Shape{2}, "masked_mean.sums");
  Tensor y = g.alloc(Shape{1}, "masked_mean(" + x.name() + ", " + mask.name() + ")");
  const MaskedMeanPush p1{n, parts, uint32_t(chunk), chw, hw, reps};
  g.rec().dispatch(op, k1, {io_input(x, texel), io_input(mask, texel), {part, Access::Write}}, p1,
                   ops::detail::grid(parts), {2.0 * n, double(x.bytes() + mask.bytes())});
  const MaskedMeanFinalPush p2{parts, eps};
  g.rec().dispatch(op, k2, {{part, Access::Read}, {y, Access::Write}, {aux, Access::Write}}, p2, {1, 1, 1},
                   {2.0 * parts, 8.0 * parts});
  if (g.needs_grad({x, mask})) {
    g.record_backward(op, {y}, [=](Graph& gg) {
      for (uint32_t wrt = 0; wrt < 2; ++wrt) {
        const Tensor& t = wrt == 0 ? x : mask;
        if (!t.requires_grad()) continue;
        GradTarget d = gg.grad_target(t);
        const Kernel& kb = io_kernel(gg.ctx(), "masked_mean_bwd", 5, texel, {0, 1},
                                     MaskedMeanBwdSpec{.wrt = wrt, .bcast = bcast});
        const MaskedMeanBwdPush bp{n, chw, hw, reps, eps, d.accumulate};
        const auto groups = wrt == 0 ? ops::detail::ew_grid(n) : ops::detail::grid(mask.numel());
        gg.rec().dispatch(std::string(op) + "_bwd", kb,
                          {io_input(x, texel), io_input(mask, texel), {aux, Access::Read},
                           {gg.grad(y), Access::Read},
                           {d.grad, d.accumulate ? Access::ReadWrite : Access::Write}},
                          bp, groups, {2.0 * n, double(x.bytes() + mask.bytes() + t.bytes())});
      }
    });
  }
  return y;
}

Tensor neg_log_one_minus(Graph& g, const Tensor& s) {
  const char* op = "neg_log_one_minus";
  Graph::OpScope scope(g, op);
  ops::detail::require_defined(op, "input", s);
  const uint32_t n = ops::detail::u32(s.numel(), op);
  const Kernel& k = g.ctx().kernels().get("neg_log", 2);
  Tensor y = g.alloc(s.shape(), "neg_log_one_minus(" + s.name() + ")");
  const NegLogPush push{n, kNegLogMax};
  g.rec().dispatch(op, k, {{s, Access::Read}, {y, Access::Write}}, push, ops::detail::ew_grid(n),
                   {3.0 * n, 2.0 * double(s.bytes())});
  if (g.needs_grad({s})) {
    g.record_backward(op, {y}, [=](Graph& gg) {
      GradTarget d = gg.grad_target(s);
      const Kernel& kb = gg.ctx().kernels().get("neg_log_bwd", 3);
      const NegLogBwdPush bp{n, kNegLogMax, d.accumulate};
      gg.rec().dispatch(std::string(op) + "_bwd", kb,
                        {{s, Access::Read}, {gg.grad(y), Access::Read},
                         {d.grad, d.accumulate ? Access::ReadWrite : Access::Write}},
                        bp, ops::detail::ew_grid(n), {2.0 * n, (3.0 + d.accumulate) * double(s.bytes())});
    });
  }
  return y;
}

}  // namespace epc::hmp
