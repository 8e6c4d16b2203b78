#include "hmp/visibility.hpp"

#include <string>

#include "engine/context.hpp"
#include "engine/kernel.hpp"
#include "engine/ops/concat.hpp"
#include "engine/ops/elementwise.hpp"
#include "engine/ops/warp.hpp"
#include "engine/ops/op_common.hpp"
#include "hmp/geometry.hpp"

namespace epc::hmp {
namespace {

// visibility_splat.comp and visibility.comp.
struct VisibilitySpec {
  bool wrap = true;  // WRAP: the fixed-point sums may wrap (flags in the accumulator's plane 1)
  std::vector<uint32_t> constants() const { return spec_words(detail::kGroups, wrap); }
};
struct SplatPush { uint32_t n, w, h, hw, chunks; };  // Push of visibility_splat.comp
static_assert(sizeof(SplatPush) == 20);

}  // namespace

Tensor visibility(Graph& g, const Tensor& flow) {
  const char* op = "visibility";
  Graph::OpScope scope(g, op);
  detail::check_image(op, "flow", flow, 2);
  const Shape& s = flow.shape();
  const int64_t n = s[0], h = s[2], w = s[3], hw = h * w;
  ops::detail::u32(n * 2 * hw, op);
  const uint32_t chunks = detail::chunks(hw);
  const auto groups = ops::detail::grid(n * chunks);
  // A plane's fixed-point sum is at most H*W * 2^16: below 2^32 unless H*W >= 2^16 pixels.
  const bool wrap = hw >= 65536;
  const Kernel& splat = g.ctx().kernels().get("visibility_splat", 2, VisibilitySpec{.wrap = wrap});
  const Kernel& convert = g.ctx().kernels().get("visibility", 2, VisibilitySpec{.wrap = wrap});
  // The accumulator holds uint bits: plane 0 the fixed-point sums, plane 1 (if wrap) the flags.
  Tensor acc = g.alloc(Shape{n, wrap ? 2 : 1, h, w}, "visibility.range(" + flow.name() + ")");
  Tensor v = g.alloc(Shape{n, 1, h, w}, "visibility(" + flow.name() + ")");
  ops::fill(g, acc, 0.0f);  // +0.0f is the all-zero bit pattern
  const SplatPush sp{uint32_t(n), uint32_t(w), uint32_t(h), uint32_t(hw), chunks};
  const double pixels = double(n) * double(hw);
  g.rec().dispatch("visibility_splat", splat, {{flow, Access::Read}, {acc, Access::ReadWrite}}, sp, groups,
                   {pixels * 30, pixels * (8.0 + 4 * 8.0)});
  const detail::PixelPush cp{uint32_t(n), uint32_t(w), uint32_t(hw), chunks};
  g.rec().dispatch("visibility_range", convert, {{acc, Access::Read}, {v, Access::Write}}, cp, groups,
                   {pixels * 3, pixels * 12.0});
  return v;
}

Tensor flow_consistency(Graph& g, const Tensor& flow_t_to_s, const Tensor& flow_s_to_t, float alpha1, float alpha2) {
  const char* op = "flow_consistency";
  if (!(alpha2 > 0)) throw Error(std::string(op) + ": alpha2 must be positive");
  detail::check_image(op, "flow_t_to_s", flow_t_to_s, 2);
  detail::check_image(op, "flow_s_to_t", flow_s_to_t, 2);
  detail::check_same_nhw(op, "flow_t_to_s", flow_t_to_s, "flow_s_to_t", flow_s_to_t);
  const Tensor fwd = ops::stop_gradient(g, flow_t_to_s);
  const Tensor back = ops::flow_warp(g, ops::stop_gradient(g, flow_s_to_t), fwd);
  auto squared_norm = [&](const Tensor& f) {
    const Tensor sq = ops::square(g, f);
    return ops::add(g, ops::slice_channels(g, sq, 0, 1), ops::slice_channels(g, sq, 1, 1));
  };
  const Tensor error = squared_norm(ops::add(g, fwd, back));
  const Tensor bound = ops::affine(g, ops::add(g, squared_norm(fwd), squared_norm(back)), alpha1, alpha2);
  // A step: bound >= alpha2 > 0, so a positive margin is at least an ulp of alpha2 and times
  // 2^100 clamps to 1 (overflow to inf included); a zero or negative margin gives 0.
  return ops::clamp(g, ops::scale(g, ops::sub(g, bound, error), 0x1p100f), 0.0f, 1.0f);
}

}  // namespace epc::hmp
