#include "engine/ops/reduce.hpp"

#include <algorithm>

#include "engine/context.hpp"
#include "engine/kernel.hpp"
#include "engine/ops/op_common.hpp"
#include "engine/ops/tensor_io.hpp"

namespace epc::ops {
namespace {

using detail::grid;
using detail::u32;

// Enough partials to keep every core busy; each reads with unit stride across lanes.
constexpr int64_t kParts = 2048;

struct SumPartialPush { uint32_t n, parts, chunk; };  // P of shaders/sum_partial.comp
static_assert(sizeof(SumPartialPush) == 12);
struct SumFinalPush { uint32_t parts; float scale; };  // P of shaders/sum_final.comp
static_assert(sizeof(SumFinalPush) == 8);
struct SumBwdPush { uint32_t n; float scale; uint32_t accumulate; };  // P of shaders/sum_bwd.comp
static_assert(sizeof(SumBwdPush) == 12);
struct MeanSpatialPush { uint32_t planes, hw, chunk; };  // P of shaders/mean_spatial.comp
static_assert(sizeof(MeanSpatialPush) == 12);
struct MeanSpatialBwdPush { uint32_t n, hw, accumulate; };  // P of shaders/mean_spatial_bwd.comp
static_assert(sizeof(MeanSpatialBwdPush) == 12);
struct SumSplitsPush { uint32_t count, splits, accumulate; };  // pc of shaders/sum_splits.comp
static_assert(sizeof(SumSplitsPush) == 12);

Tensor scaled_sum(Graph& g, const Tensor& x, bool average, const char* name) {
  Graph::OpScope scope(g, name);
  detail::require_defined(name, "input", x);
  const uint32_t n = u32(x.numel(), name);
  // Contiguous chunks (multiples of 16 floats, for aligned vec4 loads), one per partial.
  const int64_t chunk = (int64_t(detail::div_up(n, std::min<int64_t>(kParts, n))) + 15) / 16 * 16;
  const uint32_t parts = detail::div_up(n, chunk);
  const float scale = average ? 1.0f / float(n) : 1.0f;
  const bool texel = detail::texel_inputs(g.ctx(), {x});
  const Kernel& k1 = detail::io_kernel(g.ctx(), "sum_partial", 2, texel, {0});
  const Kernel& k2 = g.ctx().kernels().get("sum_final", 2);
  Tensor partial = g.alloc(Shape{parts}, std::string(name) + ".partial");
  Tensor y = g.alloc(Shape{1}, std::string(name) + "(" + x.name() + ")");
  const SumPartialPush p1{n, parts, uint32_t(chunk)};
  g.rec().dispatch(name, k1, {detail::io_input(x, texel), {partial, Access::Write}}, p1, grid(parts),
                   {double(n), double(x.bytes())});
  const SumFinalPush p2{parts, scale};
  g.rec().dispatch(name, k2, {{partial, Access::Read}, {y, Access::Write}}, p2, {1, 1, 1},
                   {double(parts), 4.0 * parts});
  if (g.needs_grad({x})) {
    g.record_backward(name, {y}, [=](Graph& gg) {
      GradTarget dx = gg.grad_target(x);
      const SumBwdPush bp{n, scale, dx.accumulate};
      const Kernel& bwd = gg.ctx().kernels().get("sum_bwd", 2);
      gg.rec().dispatch(std::string(name) + "_bwd", bwd,
                        {{gg.grad(y), Access::Read}, {dx.grad, dx.accumulate ? Access::ReadWrite : Access::Write}},
                        bp, detail::ew_grid(n), {double(n), double(x.bytes())});
    });
  }
  return y;
}

}  // namespace

Tensor sum(Graph& g, const Tensor& x) { return scaled_sum(g, x, false, "sum"); }

Tensor mean_spatial(Graph& g, const Tensor& x) {
  Graph::OpScope scope(g, "mean_spatial");
  detail::require_defined("mean_spatial", "input", x);
  const Shape& s = x.shape();
  if (s.rank() != 4) throw Error("mean_spatial: input must be [N,C,H,W], got " + s.str());
  const uint32_t n = u32(x.numel(), "mean_spatial");
  const uint32_t planes = uint32_t(s[0] * s[1]), hw = uint32_t(s[2] * s[3]);
  const Kernel& fwd = g.ctx().kernels().get("mean_spatial", 2);
  const Kernel& bwd = g.ctx().kernels().get("mean_spatial_bwd", 2);
  Tensor y = g.alloc(Shape{s[0], s[1], 1, 1}, "mean_spatial(" + x.name() + ")");
  const MeanSpatialPush push{planes, hw, std::min(hw, detail::kSerialTerms)};
  const uint32_t chunks = detail::div_up(hw, push.chunk);
  // Planes past the loop budget in chunks of kSerialTerms values (op_common.hpp): each chunk's
  // sum over H*W, added in chunk order by sum_splits; the mean itself when there is one chunk.
  const Tensor part = chunks > 1 ? g.alloc(Shape{int64_t(chunks) * planes}, y.name() + ".partial") : y;
  g.rec().dispatch("mean_spatial", fwd, {{x, Access::Read}, {part, Access::Write}}, push,
                   grid(int64_t(planes) * chunks), {double(n), double(x.bytes())});
  if (chunks > 1) detail::sum_splits(g, "mean_spatial", part, chunks, y, false);
  if (g.needs_grad({x})) {
    g.record_backward("mean_spatial", {y}, [=](Graph& gg) {
      GradTarget dx = gg.grad_target(x);
      const MeanSpatialBwdPush bp{n, hw, dx.accumulate};
      gg.rec().dispatch("mean_spatial_bwd", bwd,
                        {{gg.grad(y), Access::Read}, {dx.grad, dx.accumulate ? Access::ReadWrite : Access::Write}}, bp,
                        grid(n), {double(n), double(x.bytes())});
    });
  }
  return y;
}
Tensor mean(Graph& g, const Tensor& x) { return scaled_sum(g, x, true, "mean"); }

namespace detail {

void sum_splits(Graph& g, const std::string& op, const Tensor& part, uint32_t splits, const Tensor& out,
                bool accumulate) {
  const int64_t count = out.numel();
  if (part.numel() != int64_t(splits) * count)
    throw Error(op + ": " + std::to_string(splits) + " splits of " + std::to_string(count) + " sums need " +
                std::to_string(int64_t(splits) * count) + " partials, got " + describe(part));
  const bool texel = texel_inputs(g.ctx(), {part});
  const Kernel& k = io_kernel(g.ctx(), "sum_splits", 2, texel, {0});
  // One invocation per vec4 of sums where count is a multiple of 4 (the shader's vec4 path).
  const int64_t invocations = count % 4 == 0 ? count / 4 : count;
  const SumSplitsPush push{u32(count, op.c_str()), splits, accumulate ? 1u : 0u};
  g.rec().dispatch(op, k, {io_input(part, texel), {out, accumulate ? Access::ReadWrite : Access::Write}}, push,
                   {uint32_t(std::clamp<int64_t>(div_up(invocations, kLocal), 1, 4096)), 1, 1},
                   {double(part.numel()), double(part.bytes() + out.bytes() * (accumulate ? 2 : 1))});
}

}  // namespace detail

}  // namespace epc::ops
