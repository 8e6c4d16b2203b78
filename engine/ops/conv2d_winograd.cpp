#include "engine/ops/conv2d_winograd.hpp"

#include <algorithm>
#include <cstdlib>
#include <string>

#include "engine/context.hpp"
#include "engine/kernel.hpp"
#include "engine/kernel_variant.hpp"
#include "engine/ops/op_common.hpp"

namespace epc::ops::detail {
namespace {

constexpr uint32_t kGemmLocal = 32;  // LOCAL of shaders/conv2d_winograd_gemm.comp
constexpr uint32_t kGemmQuads = 4;   // RQ: vec4s of tiles per invocation
constexpr uint32_t kGemmChannels = 4;  // CU: input channels per iteration

struct WeightsSpec {  // shaders/conv2d_winograd_weights.comp
  uint32_t m;
  bool transposed;
  std::vector<uint32_t> constants() const { return {0, m, transposed}; }
};
struct TileSpec {  // conv2d_winograd_input.comp
  uint32_t m;
  std::vector<uint32_t> constants() const { return {0, m}; }
};
struct RowsSpec {  // conv2d_winograd_input_rows.comp
  uint32_t m;
  int32_t pw;
  std::vector<uint32_t> constants() const { return {0, m, uint32_t(pw)}; }
};
struct GemmSpec {  // conv2d_winograd_gemm.comp
  uint32_t rq, ocb, cu;
  std::vector<uint32_t> constants() const { return {0, rq, ocb, cu}; }
};
struct OutputSpec {  // conv2d_winograd_output.comp
  uint32_t m;
  bool accumulate;
  std::vector<uint32_t> constants() const { return {0, m, accumulate}; }
};
struct WgradGemmSpec {  // conv2d_winograd_wgrad_gemm.comp
  uint32_t m, ob, ib;
  std::vector<uint32_t> constants() const { return {0, m, ob, ib}; }
};
struct WeightsPush { uint32_t IN, OUT, OUTP; };
struct DyPush { uint32_t OUT, OH, OW, TH, TW, T, TQ; };
struct WgradGemmPush { uint32_t OUT, IN, TQ, QS; };
struct WgradOutputPush { uint32_t count, S, accumulate; };
constexpr uint32_t kWgradLocal = 8;   // LOCAL of conv2d_winograd_wgrad_gemm.comp
constexpr uint32_t kWgradTargetGroups = 64;  // workgroups past which the tile quads are not split
struct InputPush { uint32_t N, IN, H, W, TH, TW, T, TQ; int32_t PH, PW; };
struct GemmPush { uint32_t IN, OUTP, TQ; };
struct OutputPush { uint32_t OUT, OH, OW, TH, TW, T, TQ, OUTP, flags; float slope; };

struct Layout {
  uint32_t alpha, TH, TW, T, TQ, ocb, OUTP;
};
Layout layout_of(const WinogradPass& p, uint32_t m) {
  Layout l{};
  l.alpha = m + 2;
  l.TH = div_up(p.OH, m);
  l.TW = div_up(p.OW, m);
  l.T = p.N * l.TH * l.TW;
  l.TQ = div_up(l.T, 4);
  l.ocb = p.OUT >= 8 ? 8 : 4;
  l.OUTP = div_up(p.OUT, l.ocb) * l.ocb;
  return l;
}

}  // namespace

// Where F(4x4) measured faster than the direct kernels on lavapipe (docs/kernels.md, Winograd):
// planes of at least 32x64 with 24 or more channels on both sides. Smaller planes pay the four
// dispatches and the transforms' stores for little product; few channels on either side leave
// the product too short to gain.
bool winograd_pays(const WinogradPass& p) { return p.IN >= 24 && p.OUT >= 24 && uint64_t(p.OH) * p.OW >= 2048; }

namespace {

// EPC_CONV_WINOGRAD: 0 (never), 2 or 4 (that tile on every stride-1 3x3 pass); -1 when unset.
int forced_tile() {
  const char* env = std::getenv("EPC_CONV_WINOGRAD");
  if (env == nullptr || *env == '\0') return -1;
  if (*env == '0') return 0;
  return std::atoi(env) == 4 ? 4 : 2;
}

// The product's channel block: OB of the output channels (a multiple of 8, at most 32, in as few
// blocks as cover OUT) by IB input channels, 16 or 32 (512 accumulators at most). Measured at
// 205 -> 32, 8x32x64: 8 x 8 13.7 ms, 16 x 16 10.5, 32 x 16 9.5 (docs/kernels.md).
struct WgradBlock {
  uint32_t ob, ib;
};
WgradBlock wgrad_block(const WinogradPass& p) {
  const uint32_t blocks = div_up(p.OUT, 32u);
  const uint32_t ob = div_up(div_up(p.OUT, blocks), 8u) * 8;
  return {ob, ob >= 24 ? 16u : 32u};
}

// The product's splits of the tile quads and the quads in each: enough workgroups for every
// core, each lane within the loop budget (op_common.hpp, kMaxLoopIterations).
std::pair<uint32_t, uint32_t> wgrad_splits(const WinogradPass& p, const Layout& l) {
  const uint32_t aa = l.alpha * l.alpha;
  const WgradBlock b = wgrad_block(p);
  const uint32_t groups = div_up(p.IN, b.ib) * div_up(p.OUT, b.ob) * aa;
  const uint32_t lane_quads = div_up(l.TQ, kWgradLocal);
  uint32_t splits = std::clamp<uint32_t>(div_up(kWgradTargetGroups, groups), 1, std::max<uint32_t>(1, lane_quads / 8));
  splits = std::min(std::max(splits, div_up(lane_quads, kMaxLoopIterations)), 65535 / aa);
  const uint32_t qs = div_up(l.TQ, splits);
  return {div_up(l.TQ, qs), qs};
}

// The tile the policy gives p before the binding checks: the forced one, else F(4x4) where it
// pays on lanes8, else 0.
uint32_t policy_tile(const Context& ctx, const WinogradPass& p) {
  const int forced = forced_tile();
  if (forced >= 0) return uint32_t(forced);
  return ctx.kernel_variant() == KernelVariant::Lanes8 && winograd_pays(p) ? 4 : 0;
}

}  // namespace

uint32_t winograd_tile(Context& ctx, const WinogradPass& p) {
  const uint32_t m = policy_tile(ctx, p);
  if (m == 0) return 0;
  const Layout l = layout_of(p, m);
  const uint64_t aa = uint64_t(l.alpha) * l.alpha;
  // The transformed tensors are bound whole, as texel buffers (vec4s) and as storage buffers.
  const uint64_t texels = ctx.limits().maxTexelBufferElements, bytes = max_storage_binding(ctx);
  const uint64_t u_vec4 = aa * p.IN * l.TQ, m_vec4 = aa * l.OUTP * l.TQ, v_vec4 = aa * p.IN * l.OUTP / 4;
  if (std::max({u_vec4, m_vec4, v_vec4}) > texels || std::max({u_vec4, m_vec4, v_vec4}) * 16 > bytes) return 0;
  if (uint64_t(p.N) * p.IN * p.H * p.W > texels) return 0;
  return m;
}

namespace {

// U = B^T d B of every input tile under the output tiles of p: [AA, IN, TQ] vec4s.
Tensor record_input_transform(Graph& g, const WinogradPass& p, uint32_t m, const Tensor& src, const std::string& op) {
  const Layout l = layout_of(p, m);
  const uint32_t aa = l.alpha * l.alpha;
  KernelCache& kc = g.ctx().kernels();
  Tensor u = g.alloc(Shape{int64_t(aa) * p.IN * l.TQ * 4}, "conv2d.winograd_input");
  const InputPush ip{p.N, p.IN, p.H, p.W, l.TH, l.TW, l.T, l.TQ, p.PH, p.PW};
  // Whole tile quads in each tile row and vec4-aligned image rows: the row-segment kernel
  // (same U; EPC_WINOGRAD_TAPS=1 forces the per-tap one).
  const bool rows = l.TW % 4 == 0 && p.W % 4 == 0 && p.PW >= 0 && p.PW <= 4 &&
                    texel_buffer_fits(g.ctx(), src, TexelFormat::RGBA32F) && !env_flag("EPC_WINOGRAD_TAPS");
  const Kernel& ki = rows ? kc.get("conv2d_winograd_input_rows", 2, RowsSpec{m, p.PW}, binding_bits({0}))
                          : kc.get("conv2d_winograd_input", 2, TileSpec{m}, binding_bits({0}));
  g.rec().dispatch(op, ki,
                   {{src, Access::Read, rows ? TexelFormat::RGBA32F : TexelFormat::R32F}, {u, Access::Write}}, ip,
                   {div_up(l.TQ, kLocal), p.IN, 1}, {0.0, double(src.bytes() + u.bytes())});
  return u;
}

}  // namespace

Tensor record_winograd(Graph& g, const WinogradPass& p, uint32_t m, const Tensor& src, const Tensor& w,
                       const Tensor& bias, const Tensor& dst, const char* op, double flops) {
  const Layout l = layout_of(p, m);
  const uint32_t aa = l.alpha * l.alpha;
  const std::string name(op);
  KernelCache& kc = g.ctx().kernels();

  Tensor v = g.alloc(Shape{int64_t(aa) * p.IN * l.OUTP}, "conv2d.winograd_weights");
  const WeightsPush wp{p.IN, p.OUT, l.OUTP};
  g.rec().dispatch(name + "_wino_weights", kc.get("conv2d_winograd_weights", 2, WeightsSpec{m, p.transposed}),
                   {{w, Access::Read}, {v, Access::Write}}, wp, grid(int64_t(p.IN) * l.OUTP),
                   {0.0, double(w.bytes() + v.bytes())});

  const Tensor u = record_input_transform(g, p, m, src, name + "_wino_input");
  Tensor mt = g.alloc(Shape{int64_t(aa) * l.OUTP * l.TQ * 4}, "conv2d.winograd_product");
  const GemmPush gp{p.IN, l.OUTP, l.TQ};
  g.rec().dispatch(name + "_wino_gemm", kc.get("conv2d_winograd_gemm", 3, GemmSpec{kGemmQuads, l.ocb, kGemmChannels}, binding_bits({0, 1})),
                   {{u, Access::Read, TexelFormat::RGBA32F}, {v, Access::Read, TexelFormat::RGBA32F},
                    {mt, Access::Write}},
                   gp, {div_up(l.TQ, kGemmLocal * kGemmQuads), l.OUTP / l.ocb, aa},
                   {2.0 * aa * p.IN * l.OUTP * l.TQ * 4.0, double(u.bytes() + v.bytes() + mt.bytes())});

  const bool accumulate = (p.flags & 2u) != 0;
  const OutputPush op_push{p.OUT, p.OH, p.OW, l.TH, l.TW, l.T, l.TQ, l.OUTP, p.flags, p.slope};
  g.rec().dispatch(name, kc.get("conv2d_winograd_output", 4, OutputSpec{m, accumulate}, binding_bits({0, 3})),
                   {{mt, Access::Read, TexelFormat::RGBA32F},
                    {bias.defined() ? bias : w, Access::Read},
                    {dst, accumulate ? Access::ReadWrite : Access::Write},
                    // the accumulating reads' view (a view bound anyway stands in otherwise)
                    accumulate ? Binding{dst, Access::Read, TexelFormat::R32F} : Binding{mt, Access::Read, TexelFormat::RGBA32F}},
                   op_push, {div_up(l.TQ, kLocal), p.OUT, 1}, {flops, double(mt.bytes() + dst.bytes())});
  return u;
}

// The weight gradient's tile: as the forward's, where the subgroup holds the product's
// workgroup and the tensors fit their bindings.
uint32_t winograd_weight_tile(Context& ctx, const WinogradPass& p) {
  const uint32_t m = policy_tile(ctx, p);
  if (m == 0 || p.transposed || ctx.subgroups().size < kWgradLocal || env_flag("EPC_CONV_WINOGRAD_DIRECT_WEIGHT"))
    return 0;
  const Layout l = layout_of(p, m);
  const uint64_t aa = uint64_t(l.alpha) * l.alpha;
  const uint64_t texels = ctx.limits().maxTexelBufferElements, bytes = max_storage_binding(ctx);
  const uint64_t vec4s = aa * std::max(p.IN, p.OUT) * l.TQ;
  if (vec4s > texels || vec4s * 16 > bytes) return 0;
  if (uint64_t(p.N) * std::max(uint64_t(p.IN) * p.H * p.W, uint64_t(p.OUT) * p.OH * p.OW) > texels) return 0;
  const uint64_t part = uint64_t(wgrad_splits(p, l).first) * aa * p.IN * p.OUT;
  if (part > texels || part * 4 > bytes) return 0;
  return m;
}

void record_winograd_weight_grad(Graph& g, const WinogradPass& p, uint32_t m, const Tensor& dy, const Tensor& x,
                                 Tensor u, const Tensor& dw, bool accumulate, const char* op, double flops) {
  const Layout l = layout_of(p, m);
  const uint32_t aa = l.alpha * l.alpha;
  const std::string name(op);
  KernelCache& kc = g.ctx().kernels();
  if (!u.defined()) u = record_input_transform(g, p, m, x, name + "_wino_input");

  Tensor d = g.alloc(Shape{int64_t(aa) * p.OUT * l.TQ * 4}, "conv2d.winograd_dy");
  const DyPush dp{p.OUT, p.OH, p.OW, l.TH, l.TW, l.T, l.TQ};
  g.rec().dispatch(name + "_wino_dy", kc.get("conv2d_winograd_dy", 2, TileSpec{m}, binding_bits({0})),
                   {{dy, Access::Read, TexelFormat::R32F}, {d, Access::Write}}, dp,
                   {div_up(l.TQ, kLocal), p.OUT, 1}, {0.0, double(dy.bytes() + d.bytes())});

  const WgradBlock b = wgrad_block(p);
  const uint32_t gx = div_up(p.IN, b.ib), gy = div_up(p.OUT, b.ob);
  const auto [splits, qs] = wgrad_splits(p, l);
  const int64_t count = int64_t(p.OUT) * p.IN;
  Tensor part = g.alloc(Shape{int64_t(splits) * aa * count}, dw.name() + ".partial");
  const WgradGemmPush gp{p.OUT, p.IN, l.TQ, qs};
  g.rec().dispatch(name + "_wino_gemm",
                   kc.get("conv2d_winograd_wgrad_gemm", 3, WgradGemmSpec{m, b.ob, b.ib}, binding_bits({0, 1})),
                   {{d, Access::Read, TexelFormat::RGBA32F}, {u, Access::Read, TexelFormat::RGBA32F}, {part, Access::Write}},
                   gp, {gx, gy, aa * splits}, {2.0 * aa * double(count) * l.TQ * 4.0, double(u.bytes() + d.bytes() + part.bytes())});

  const WgradOutputPush op_push{uint32_t(count), splits, accumulate};
  g.rec().dispatch(name, kc.get("conv2d_winograd_wgrad_output", 2, TileSpec{m}, binding_bits({0})),
                   {{part, Access::Read, TexelFormat::R32F}, {dw, accumulate ? Access::ReadWrite : Access::Write}},
                   op_push, grid(count), {flops, double(part.bytes() + dw.bytes() * (accumulate ? 2 : 1))});
}

}  // namespace epc::ops::detail
