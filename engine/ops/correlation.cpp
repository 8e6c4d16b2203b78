#include "engine/ops/correlation.hpp"

#include <cstdio>
#include <cstdlib>

#include "engine/context.hpp"
#include "engine/kernel.hpp"
#include "engine/ops/op_common.hpp"

namespace epc::ops {
namespace {

using detail::div_up;
using detail::u32;

struct CorrPush {  // shaders/common/correlation.glsl
  uint32_t N, C, H, W;
  int32_t d;
  uint32_t K;
  float inv_c;
  uint32_t accumulate;
  uint32_t xgroups, ygroups, subgroups;
};

constexpr uint32_t kSG = 8;  // subgroups (of 8 lanes) per workgroup

// Tile of one subgroup: TY x TX lane tiles of LR x LC pixels (see common/correlation.glsl).
struct CorrTile {
  uint32_t LR = 2, LC = 4, TY = 2, TX = 2;
};

CorrTile tile_for(int /*d*/) {
  CorrTile t;
  if (const char* s = std::getenv("EPC_CORR_TUNE")) {
    std::sscanf(s, "%u,%u,%u", &t.LR, &t.TY, &t.TX);
    t.LC = 8 / t.LR;
  }
  return t;
}

// Forward loads through uniform texel buffers (correlation_texel.comp) where the device takes
// the tensors as texel buffers, else (or with EPC_CORR_SSBO=1: A/B and tests) through storage
// buffers (correlation.comp). Same results bit for bit.
bool use_texel(const Context& ctx, const Tensor& a, const Tensor& b, bool vec4) {
  return !detail::env_flag("EPC_CORR_SSBO") && texel_buffer_fits(ctx, a, TexelFormat::R32F) &&
         texel_buffer_fits(ctx, b, vec4 ? TexelFormat::RGBA32F : TexelFormat::R32F);
}

}  // namespace

Tensor correlation(Graph& g, const Tensor& a, const Tensor& b, int d) {
  const char* op = "correlation";
  Graph::OpScope scope(g, op);
  detail::require_defined(a, op, "first input");
  detail::require_defined(b, op, "second input");
  const Shape& sa = a.shape();
  const Shape& sb = b.shape();
  if (sa.rank() != 4 || sb.rank() != 4 || sa != sb)
    throw Error(std::string(op) + ": inputs must be two [N,C,H,W] tensors of the same shape; got " + sa.str() +
                " and " + sb.str());
  if (d < 0 || d > kMaxCorrelationDisplacement)
    throw Error(std::string(op) + ": max displacement " + std::to_string(d) + " outside 0.." +
                std::to_string(kMaxCorrelationDisplacement) + " (inputs " + sa.str() + ")");
  const int64_t D = 2 * d + 1;
  const Shape out{sa[0], D * D, sa[2], sa[3]};
  u32(out.numel(), op);
  u32(a.numel(), op);

  const CorrTile t = tile_for(d);
  CorrPush push{};
  push.N = u32(sa[0], op);
  push.C = u32(sa[1], op);
  push.H = u32(sa[2], op);
  push.W = u32(sa[3], op);
  push.d = d;
  push.K = uint32_t(D * D);
  push.inv_c = 1.0f / float(sa[1]);
  push.xgroups = div_up(push.W, t.LC * t.TX);
  push.ygroups = div_up(push.H, t.LR * t.TY);
  push.subgroups = u32(int64_t(push.xgroups) * push.ygroups * push.N, op);
  const std::vector<uint32_t> spec{kSG * 8, uint32_t(d), t.LR, t.LC, t.TY, t.TX, kSG, uint32_t(sa[3] % 4 == 0)};
  const auto groups = detail::grid(push.subgroups, kSG);

  Tensor y = g.alloc(out, "correlation(" + a.name() + ", " + b.name() + ")");
  const double macs = double(out.numel()) * double(sa[1]);
  const OpCost cost{2 * macs, double(a.bytes() + b.bytes() + y.bytes())};
  const bool vec4 = sa[3] % 4 == 0;
  if (use_texel(g.ctx(), a, b, vec4)) {
    const Kernel& fwd = g.ctx().kernels().get("correlation_texel", 3, spec, 0b011);
    g.rec().dispatch(op, fwd,
                     {{a, Access::Read, TexelFormat::R32F},
                      {b, Access::Read, vec4 ? TexelFormat::RGBA32F : TexelFormat::R32F},
                      {y, Access::Write}},
                     push, groups, cost);
  } else {
    const Kernel& fwd = g.ctx().kernels().get("correlation", 3, spec);
    g.rec().dispatch(op, fwd, {{a, Access::Read}, {b, Access::Read}, {y, Access::Write}}, push, groups, cost);
  }
  if (g.needs_grad({a, b})) {
    g.record_backward(op, {y}, [=](Graph& gg) {
      const Tensor dy = gg.grad(y);
      for (int wrt = 0; wrt < 2; ++wrt) {
        const Tensor& target = wrt == 0 ? a : b;
        const Tensor& other = wrt == 0 ? b : a;
        if (!target.requires_grad()) continue;
        GradTarget dx = gg.grad_target(target);
        CorrPush bp = push;
        bp.accumulate = dx.accumulate;
        const Kernel& k = gg.ctx().kernels().get(wrt == 0 ? "correlation_bwd_a" : "correlation_bwd_b", 3, spec);
        gg.rec().dispatch(wrt == 0 ? "correlation_bwd_a" : "correlation_bwd_b", k,
                          {{dy, Access::Read}, {other, Access::Read},
                           {dx.grad, dx.accumulate ? Access::ReadWrite : Access::Write}},
                          bp, groups, {2 * macs, double(dy.bytes() + other.bytes() + target.bytes())});
      }
    });
  }
  return y;
}

}  // namespace epc::ops
