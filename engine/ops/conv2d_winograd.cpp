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
struct WeightsPush { uint32_t IN, OUT, OUTP; };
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

uint32_t winograd_tile(Context& ctx, const WinogradPass& p) {
  const char* env = std::getenv("EPC_CONV_WINOGRAD");
  uint32_t m = 4;
  if (env != nullptr && *env != '\0') {
    if (*env == '0') return 0;
    m = std::atoi(env) == 4 ? 4 : 2;
  } else if (ctx.kernel_variant() != KernelVariant::Lanes8 || !winograd_pays(p)) {
    return 0;
  }
  const Layout l = layout_of(p, m);
  const uint64_t aa = uint64_t(l.alpha) * l.alpha;
  // The transformed tensors are bound whole, as texel buffers (vec4s) and as storage buffers.
  const uint64_t texels = ctx.limits().maxTexelBufferElements, bytes = max_storage_binding(ctx);
  const uint64_t u_vec4 = aa * p.IN * l.TQ, m_vec4 = aa * l.OUTP * l.TQ, v_vec4 = aa * p.IN * l.OUTP / 4;
  if (std::max({u_vec4, m_vec4, v_vec4}) > texels || std::max({u_vec4, m_vec4, v_vec4}) * 16 > bytes) return 0;
  if (uint64_t(p.N) * p.IN * p.H * p.W > texels) return 0;
  return m;
}

void record_winograd(Graph& g, const WinogradPass& p, uint32_t m, const Tensor& src, const Tensor& w,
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

  Tensor u = g.alloc(Shape{int64_t(aa) * p.IN * l.TQ * 4}, "conv2d.winograd_input");
  const InputPush ip{p.N, p.IN, p.H, p.W, l.TH, l.TW, l.T, l.TQ, p.PH, p.PW};
  // Whole tile quads in each tile row and vec4-aligned image rows: the row-segment kernel
  // (same U; EPC_WINOGRAD_TAPS=1 forces the per-tap one).
  const bool rows = l.TW % 4 == 0 && p.W % 4 == 0 && p.PW >= 0 && p.PW <= 4 &&
                    texel_buffer_fits(g.ctx(), src, TexelFormat::RGBA32F) && !env_flag("EPC_WINOGRAD_TAPS");
  const Kernel& ki = rows ? kc.get("conv2d_winograd_input_rows", 2, RowsSpec{m, p.PW}, binding_bits({0}))
                          : kc.get("conv2d_winograd_input", 2, TileSpec{m}, binding_bits({0}));
  g.rec().dispatch(name + "_wino_input", ki,
                   {{src, Access::Read, rows ? TexelFormat::RGBA32F : TexelFormat::R32F}, {u, Access::Write}}, ip,
                   {div_up(l.TQ, kLocal), p.IN, 1}, {0.0, double(src.bytes() + u.bytes())});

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
}

}  // namespace epc::ops::detail
