#include "engine/ops/correlation.hpp"

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>

#include "engine/context.hpp"
#include "engine/kernel.hpp"
#include "engine/ops/op_common.hpp"

namespace epc::ops {
namespace {

using detail::div_up;
using detail::u32;

// CorrPush of shaders/common/correlation.glsl (lanes8) and common/correlation_gpu.glsl (tiled,
// generic).
struct CorrPush {
  uint32_t N, C, H, W;
  int32_t d;
  uint32_t K;
  float inv_c;
  uint32_t accumulate;
  uint32_t xgroups, ygroups;  // tiles per row / column
  uint32_t subgroups;         // lanes8: subgroups; tiled: workgroups; generic: invocations
};
static_assert(sizeof(CorrPush) == 44);

constexpr uint32_t kSG = 8;  // subgroups (of 8 lanes) per workgroup

// Tile of one subgroup: TY x TX lane tiles of LR x LC pixels (see common/correlation.glsl).
struct CorrTile {
  uint32_t LR = 2, LC = 4, TY = 2, TX = 2;
};

// shaders/common/correlation.glsl: correlation.comp, correlation_texel.comp, correlation_bwd_{a,b}.comp.
struct CorrSpec {
  uint32_t local;  // local_size_x_id 0: 8 * SG
  int32_t d;       // DMAX
  CorrTile tile;   // LR, LC, TY, TX
  uint32_t SG;     // subgroups per workgroup
  bool vec4;       // VEC4: W % 4 == 0
  std::vector<uint32_t> constants() const { return spec_words(local, d, tile.LR, tile.LC, tile.TY, tile.TX, SG, vec4); }
};

CorrTile tile_for(int d) {
  CorrTile t;
  // Beyond d = 4 (PWC-Net's) one lane tile per subgroup: the register grid of 2 x 2 lane
  // tiles at d = 8 (4 x 18 x 20 accumulators per lane, all unrolled) took lavapipe ~2 minutes
  // to compile (fwd + bwd), one tile ~14 s; the bits do not depend on the tile.
  if (d > 4) t.TY = t.TX = 1;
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

// --- kernel variants tiled and generic (any subgroup size) -------------------------------
// Registers per invocation for the displacement rows of one pass (forward) or one row chunk
// (backward): (2d+1)^2 up to d = 4 (81, one pass, the PWC-Net case), else split into the
// fewest passes of at most kMaxRegisterTerms: d = 5, 6 -> 2, d = 7 -> 3, d = 8 -> 4 (RB 5 x 17).
constexpr uint32_t kMaxRegisterTerms = 96;
uint32_t register_rows(int d) {
  const uint32_t D = uint32_t(2 * d + 1);
  const uint32_t passes = div_up(D * D, kMaxRegisterTerms);
  return div_up(D, passes);
}

// Tile of the tiled kernels: 32 x 8 pixels (a row of 32 consecutive pixels per 32 invocations:
// coalesced loads and stores, conflict-free shared-memory rows), EPC_CORR_TILED_TUNE=TW,TH to
// try others (TW * TH a multiple of 32). Fewer rows where the device caps the workgroup size
// below 256 (the spec guarantees 128).
struct TiledGeometry {
  uint32_t TW = 32, TH = 8;
};
// shaders/common/correlation_tiled.glsl: correlation_tiled.comp, correlation_tiled_bwd_{a,b}.comp.
struct CorrTiledSpec {
  TiledGeometry tile;  // TW, TH (local_size_x_id 0: TW * TH)
  int32_t d;           // DMAX
  uint32_t CC, RB;     // channels per shared-memory chunk, register rows
  std::vector<uint32_t> constants() const { return spec_words(tile.TW * tile.TH, d, tile.TW, tile.TH, CC, RB); }
};

// correlation_generic.comp and correlation_generic_{bwd_a,bwd_b}.comp: DMAX (constant_id 1 of
// common/correlation_gpu.glsl). Their local size is EPC_LOCAL; word 0 is the one of the tiled
// kernels, unused here.
struct CorrGenericSpec {
  int32_t d;  // DMAX
  std::vector<uint32_t> constants() const { return spec_words(detail::kLocal, d); }
};

TiledGeometry tiled_geometry(const Context& ctx) {
  TiledGeometry t;
  if (const char* s = std::getenv("EPC_CORR_TILED_TUNE")) {
    TiledGeometry u;
    if (std::sscanf(s, "%u,%u", &u.TW, &u.TH) == 2 && u.TW >= 1 && u.TH >= 1 && u.TW * u.TH % 32 == 0) t = u;
  }
  while (t.TW * t.TH > ctx.limits().maxComputeWorkGroupInvocations && t.TH > 1) t.TH /= 2;
  return t;
}

// Channels per shared-memory chunk: the most of 8, 4, 2, 1 whose window (floats_per_channel
// floats each) fits the device's shared memory, at most 32 KiB (room for more than one
// workgroup per multiprocessor). Any device fits 2 (the spec guarantees 16 KiB; the largest
// window, d = 8 backward with a 32 x 8 tile, is 24 x 48 floats).
uint32_t chunk_channels(const Context& ctx, uint32_t floats_per_channel, const char* op) {
  const uint32_t budget = std::min<uint32_t>(ctx.limits().maxComputeSharedMemorySize, 32768);
  for (uint32_t cc : {8u, 4u, 2u, 1u})
    if (cc * floats_per_channel * 4 <= budget) return cc;
  throw Error(std::string(op) + ": a correlation window of " + std::to_string(floats_per_channel * 4) +
              " bytes does not fit the device's " + std::to_string(budget) + " bytes of shared memory");
}

}  // namespace

Tensor correlation(Graph& g, const Tensor& a, const Tensor& b, int d) {
  const char* op = "correlation";
  Graph::OpScope scope(g, op);
  detail::require_defined(op, "first input", a);
  detail::require_defined(op, "second input", b);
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

  CorrPush push{};
  push.N = u32(sa[0], op);
  push.C = u32(sa[1], op);
  push.H = u32(sa[2], op);
  push.W = u32(sa[3], op);
  push.d = d;
  push.K = uint32_t(D * D);
  push.inv_c = 1.0f / float(sa[1]);

  // The kernels, their geometry and launch grids, by kernel variant (kernel_variant.hpp).
  // lanes8: the register-blocked 8-lane subgroup kernels (texel-buffer forward where the
  // tensors fit, else storage buffers). tiled: shared-memory tiles, one pixel per invocation
  // (correlation_tiled*.comp). generic: one output element per invocation
  // (correlation_generic*.comp), the correctness fallback that needs neither subgroups nor
  // shared memory. Every variant sums in the same order: the same bits.
  const KernelVariant variant = g.ctx().kernel_variant();
  const bool vec4 = sa[3] % 4 == 0;
  const Kernel* fwd = nullptr;
  std::vector<Binding> fwd_io;
  std::array<uint32_t, 3> fwd_groups{}, bwd_groups{};
  std::vector<uint32_t> bwd_spec;  // the backward kernels' constants (of the spec structs above)
  const char* bwd_a = nullptr;
  const char* bwd_b = nullptr;
  CorrPush fwd_push = push, bwd_push = push;
  if (variant == KernelVariant::Lanes8) {
    const CorrTile t = tile_for(d);
    push.xgroups = div_up(push.W, t.LC * t.TX);
    push.ygroups = div_up(push.H, t.LR * t.TY);
    push.subgroups = u32(int64_t(push.xgroups) * push.ygroups * push.N, op);
    fwd_push = bwd_push = push;
    bwd_spec = CorrSpec{.local = kSG * 8, .d = d, .tile = t, .SG = kSG, .vec4 = vec4}.constants();
    fwd_groups = bwd_groups = detail::grid(push.subgroups, kSG);
    bwd_a = "correlation_bwd_a";
    bwd_b = "correlation_bwd_b";
    if (use_texel(g.ctx(), a, b, vec4)) {
      fwd = &g.ctx().kernels().get("correlation_texel", 3, bwd_spec, binding_bits({0, 1}));
      fwd_io = {{a, Access::Read, TexelFormat::R32F}, {b, Access::Read, vec4 ? TexelFormat::RGBA32F : TexelFormat::R32F}};
    } else {
      fwd = &g.ctx().kernels().get("correlation", 3, bwd_spec);
      fwd_io = {{a, Access::Read}, {b, Access::Read}};
    }
  } else if (variant == KernelVariant::Tiled) {
    // Forward: workgroups over (tile, pass); a pass owns RB displacement rows and a window
    // of TH + RB - 1 rows. Backward: one workgroup per tile, a window of TH + 2d rows.
    const TiledGeometry t = tiled_geometry(g.ctx());
    const uint32_t RB = register_rows(d), passes = div_up(uint32_t(D), RB);
    const uint32_t WW = t.TW + 2 * uint32_t(d);
    const uint32_t ccf = chunk_channels(g.ctx(), (t.TH + RB - 1) * WW, op);
    const uint32_t ccb = chunk_channels(g.ctx(), (t.TH + 2 * uint32_t(d)) * WW, op);
    push.xgroups = div_up(push.W, t.TW);
    push.ygroups = div_up(push.H, t.TH);
    const int64_t tiles = int64_t(push.xgroups) * push.ygroups * push.N;
    fwd_push = bwd_push = push;
    fwd_push.subgroups = u32(tiles * passes, op);  // the shaders' `groups`
    bwd_push.subgroups = u32(tiles, op);
    fwd_groups = detail::grid(fwd_push.subgroups, 1);
    bwd_groups = detail::grid(bwd_push.subgroups, 1);
    fwd = &g.ctx().kernels().get("correlation_tiled", 3, CorrTiledSpec{.tile = t, .d = d, .CC = ccf, .RB = RB});
    fwd_io = {{a, Access::Read}, {b, Access::Read}};
    bwd_spec = CorrTiledSpec{.tile = t, .d = d, .CC = ccb, .RB = RB}.constants();
    bwd_a = "correlation_tiled_bwd_a";
    bwd_b = "correlation_tiled_bwd_b";
  } else {
    fwd_push.subgroups = u32(out.numel(), op);  // the shaders' `groups`: invocations
    bwd_push.subgroups = u32(a.numel(), op);
    fwd_groups = detail::grid(out.numel());
    bwd_groups = detail::grid(a.numel());
    fwd = &g.ctx().kernels().get("correlation_generic", 3, CorrGenericSpec{.d = d});
    fwd_io = {{a, Access::Read}, {b, Access::Read}};
    bwd_spec = CorrGenericSpec{.d = d}.constants();
    bwd_a = "correlation_generic_bwd_a";
    bwd_b = "correlation_generic_bwd_b";
  }

  Tensor y = g.alloc(out, "correlation(" + a.name() + ", " + b.name() + ")");
  const double macs = double(out.numel()) * double(sa[1]);
  const OpCost cost{2 * macs, double(a.bytes() + b.bytes() + y.bytes())};
  fwd_io.push_back({y, Access::Write});
  g.rec().dispatch(op, *fwd, fwd_io, fwd_push, fwd_groups, cost);
  if (g.needs_grad({a, b})) {
    g.record_backward(op, {y}, [=](Graph& gg) {
      const Tensor dy = gg.grad(y);
      for (int wrt = 0; wrt < 2; ++wrt) {
        const Tensor& target = wrt == 0 ? a : b;
        const Tensor& other = wrt == 0 ? b : a;
        if (!target.requires_grad()) continue;
        GradTarget dx = gg.grad_target(target);
        CorrPush bp = bwd_push;
        bp.accumulate = dx.accumulate;
        const char* name = wrt == 0 ? "correlation_bwd_a" : "correlation_bwd_b";
        const Kernel& k = gg.ctx().kernels().get(wrt == 0 ? bwd_a : bwd_b, 3, bwd_spec);
        gg.rec().dispatch(name, k,
                          {{dy, Access::Read}, {other, Access::Read},
                           {dx.grad, dx.accumulate ? Access::ReadWrite : Access::Write}},
                          bp, bwd_groups, {2 * macs, double(dy.bytes() + other.bytes() + target.bytes())});
      }
    });
  }
  return y;
}

}  // namespace epc::ops
