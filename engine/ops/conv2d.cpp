#include "engine/ops/conv2d.hpp"

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <tuple>

#include "engine/context.hpp"
#include "engine/format.hpp"
#include "engine/kernel.hpp"
#include "engine/ops/conv2d_winograd.hpp"
#include "engine/ops/elementwise.hpp"
#include "engine/ops/op_common.hpp"
#include "engine/ops/reduce.hpp"
#include "engine/ops/tensor_io.hpp"

// Kernels (shaders/conv2d*.comp; see docs in each shader), by kernel variant
// (Context::kernel_variant(), engine/kernel_variant.hpp):
//                   lanes8 (8-lane subgroups)             tiled (any device)            generic
//   forward         conv2d_direct (MODE 0)                conv2d_tiled                  conv2d
//                   winograd F(4x4) (3x3 s1, large planes; conv2d_winograd.hpp)
//                   conv2d_pixel_lanes (OC <= 4)
//                   conv2d_column_quads (OC <= 16, rows of 4-multiples; + conv2d_pack_weights)
//   backward data   conv2d_direct (MODE 1, transposed)    conv2d_tiled_bwd_data         conv2d_bwd_data
//                   winograd F(4x4) (as the forward)
//                   conv2d_column_quads_bwd_data (C <= 16, rows of 4-multiples)
//   backward weight conv2d_bwd_weight_direct (split-K)    conv2d_tiled_bwd_weight       conv2d_bwd_weight
//                   winograd F(4x4) (where the forward takes it, reading its input transform)
//                   all three + sum_splits (partial slices summed in split order; the direct
//                   kernel writes dw itself when it has one split)
//   backward bias   conv2d_bwd_bias + sum_splits (every variant)
// lanes8: register-blocked kernels built on 8-lane subgroup shuffles (lavapipe); shapes whose
// tiles do not fit their register budget take the generic kernels. tiled: shared-memory tiled
// implicit GEMM without subgroup operations (GPUs), every legal shape. generic: one output
// per invocation, every legal shape. plan_pass() below is the one place that decides.

namespace epc::ops {
namespace {

using detail::Conv2dPass;
using detail::Conv2dPassArgs;
using detail::div_up;
using detail::kLocal;
using detail::u32;

struct ConvPush {  // ConvPush of shaders/common/conv2d_push.glsl
  uint32_t N, C, H, W, OC, OH, OW, KH, KW, SH, SW;
  int32_t PH, PW;
  uint32_t DH, DW, flags;
  uint32_t split_rows, splits, n0;
  float slope;
};
static_assert(sizeof(ConvPush) == 80);
// Bits of ConvPush::flags: CONV_HAS_BIAS, CONV_ACCUMULATE, CONV_LEAKY_RELU, CONV_RELU.
constexpr uint32_t kHasBias = 1, kAccumulate = 2, kLeakyRelu = 4, kRelu = 8;

// ---- specialization constants of the kernels ----------------------------------------------

// The kernel window, stride and dilation as the lanes8 kernels take them (KH_ .. DW_).
struct Window {
  uint32_t KH, KW, SH, SW, DH, DW;
};
Window window_of(const ConvPush& c) { return {c.KH, c.KW, c.SH, c.SW, c.DH, c.DW}; }

struct DirectSpec {  // shaders/common/conv2d_direct.glsl (conv2d_direct.comp, conv2d_direct_texel.comp)
  uint32_t local;        // local_size_x_id 0: 8 * SG
  uint32_t Q, R, P;      // channel groups of 8, rows and pixels per invocation
  Window window;
  uint32_t SG;           // subgroups per workgroup
  bool transposed;       // MODE 1: the backward-data form
  uint32_t IR, IC;       // input tile rows and columns
  uint32_t E0H, E0W;     // MODE 1 tap offsets
  bool accumulate;       // ACCUMULATE
  std::vector<uint32_t> constants() const {
    return spec_words(local, Q, R, P, window.KH, window.KW, window.SH, window.SW, window.DH, window.DW, SG,
                      transposed, IR, IC, E0H, E0W, accumulate);
  }
};
struct PixelLanesSpec {  // shaders/conv2d_pixel_lanes.comp
  uint32_t local;        // local_size_x_id 0: 8 * SG
  uint32_t OCN, R, PJ;   // output channels (all), rows per invocation, columns per lane
  Window window;
  uint32_t SG, IR;       // subgroups per workgroup, input rows of the tile
  bool accumulate;       // ACCUMULATE
  std::vector<uint32_t> constants() const {
    return spec_words(local, OCN, R, PJ, window.KH, window.KW, window.SH, window.SW, window.DH, window.DW, SG, IR,
                      accumulate);
  }
};
struct ColumnQuadsSpec {  // shaders/conv2d_column_quads.comp
  uint32_t local;          // local_size_x_id 0: 8 * SG
  uint32_t OCN, R;         // output channels and rows per invocation
  uint32_t KH, KW, SH, SW;
  uint32_t IR, E, QB;      // input rows of the tile, first tap's place in the span, vec4s per row
  bool accumulate;         // ACCUMULATE
  uint32_t DH, DW;
  std::vector<uint32_t> constants() const {
    return spec_words(local, OCN, R, KH, KW, SH, SW, IR, E, QB, accumulate, DH, DW);
  }
};
struct ColumnQuadsTSpec {  // shaders/conv2d_column_quads_bwd_data.comp
  uint32_t local;          // local_size_x_id 0: 8 * SG
  uint32_t OCN, R;         // dx channels and rows per invocation
  uint32_t KH, KW, SH, SW;
  int32_t OFFH;            // first dy row of the tile, relative
  uint32_t IR;             // dy rows of the tile
  int32_t OFFW;            // first dy column, relative to 4g
  uint32_t QB;             // vec4s per dy row
  bool accumulate;         // ACCUMULATE
  uint32_t PH, PW, EW;
  int32_t QOFF;
  std::vector<uint32_t> constants() const {
    return spec_words(local, OCN, R, KH, KW, SH, SW, OFFH, IR, OFFW, QB, accumulate, PH, PW, EW, QOFF);
  }
};
// shaders/common/conv2d_bwd_weight_direct.glsl (conv2d_bwd_weight_direct.comp, *_texel.comp)
struct WeightDirectSpec {
  uint32_t local;        // local_size_x_id 0: one subgroup of 8
  uint32_t OCB, P;       // output channels per invocation, pixels per step
  Window window;
  uint32_t KYL, IC;      // kernel rows over lanes (0 / 1), x columns per row and step
  uint32_t RS;           // output rows per step
  std::vector<uint32_t> constants() const {
    return spec_words(local, OCB, P, window.KH, window.KW, window.SH, window.SW, window.DH, window.DW, KYL, IC, RS);
  }
};
struct GenericSpec {  // shaders/conv2d.comp
  uint32_t OCB;  // output channels per invocation
  std::vector<uint32_t> constants() const { return spec_words(OCB); }
};

constexpr uint32_t kGenericOcBlock = 8;
// Register budget of the direct kernels: unrolled FMAs per input channel and tile sizes.
// Bigger tiles than these ran no faster on lavapipe but took LLVM several times longer to
// compile (pipeline creation on lavapipe compiles the unrolled code: 1-2 s at these sizes).
constexpr uint32_t kMaxUnrolledFmas = 4096;
constexpr uint32_t kMaxTileCols = 48;
constexpr uint32_t kMaxTileRows = 40;
constexpr uint32_t kMaxWeightAccumulators = 640;
// Output channels per invocation of the weight gradient: 64 ran ~10% faster than 32 on the
// 3x3 64->64 layer (49 vs 44 GFLOP/s) but took three times as long to compile (5 s, 1.6 s).
constexpr uint32_t kMaxWeightOcBlock = 32;
constexpr uint32_t kMaxWeightXRegisters = 128;  // x values an invocation of conv2d_bwd_weight_direct holds per step
// Split-K of the weight gradient: enough workgroups to occupy the device, each split at
// least a few output rows long, and the partial buffer within reason.
constexpr uint32_t kTargetWorkgroups = 64;
constexpr uint32_t kMinSplitRows = 4;
constexpr int64_t kMaxPartialFloats = int64_t(8) << 20;
// Tiled kernels (GPUs): K step, and split-K of the weight gradient sized for a GPU (about two
// waves of workgroups on ~100 compute units), each split at least this many output pixels.
constexpr uint32_t kTiledBK = 8;
constexpr uint32_t kTiledTargetWorkgroups = 1024;
constexpr uint32_t kTiledMinSplitPixels = 256;
// Bias gradient: (channel, split) partial sums, enough of them to occupy the device.
constexpr uint32_t kTargetBiasInvocations = 2048;

std::string conv_desc(const Shape& x, const Shape& w, const Conv2dParams& p) {
  return "input " + x.str() + ", weight " + w.str() + ", stride " + std::to_string(p.stride_h) + "x" +
         std::to_string(p.stride_w) + ", padding " + std::to_string(p.pad_h) + "x" + std::to_string(p.pad_w) +
         ", dilation " + std::to_string(p.dilation_h) + "x" + std::to_string(p.dilation_w);
}

int64_t pmod(int64_t a, int64_t m) { return ((a % m) + m) % m; }

ConvPush make_push(const Shape& x, const Shape& w, const Shape& y, const Conv2dParams& p) {
  ConvPush push{};
  push.N = u32(x[0], "conv2d");
  push.C = u32(x[1], "conv2d");
  push.H = u32(x[2], "conv2d");
  push.W = u32(x[3], "conv2d");
  push.OC = u32(y[1], "conv2d");
  push.OH = u32(y[2], "conv2d");
  push.OW = u32(y[3], "conv2d");
  push.KH = u32(w[2], "conv2d");
  push.KW = u32(w[3], "conv2d");
  push.SH = uint32_t(p.stride_h);
  push.SW = uint32_t(p.stride_w);
  push.PH = p.pad_h;
  push.PW = p.pad_w;
  push.DH = uint32_t(p.dilation_h);
  push.DW = uint32_t(p.dilation_w);
  // Flat indices in the shaders are 32-bit.
  u32(x.numel(), "conv2d");
  u32(y.numel(), "conv2d");
  u32(w.numel(), "conv2d");
  return push;
}

double conv_macs(const ConvPush& c) {
  return double(c.N) * c.OC * c.OH * c.OW * double(c.C) * c.KH * c.KW;
}

// ---- conv2d_direct: tile choice --------------------------------------------------------

struct DirectTile {
  bool ok = false;
  uint32_t Q = 1, R = 4, P = 16, SG = 1, IR = 0, IC = 0, E0H = 0, E0W = 0;
  uint32_t groups_x = 0, groups_y = 0, ocwgs = 0;  // ocwgs: workgroups along channels per image
  std::string name;
};

// transposed: the backward-data form (output dx [N,C,H,W] from dy [N,OC,OH,OW]).
DirectTile direct_tile(const ConvPush& c, bool transposed) {
  DirectTile t;
  const uint32_t out_c = transposed ? c.C : c.OC, out_h = transposed ? c.H : c.OH, out_w = transposed ? c.W : c.OW;
  const uint32_t kk = c.KH * c.KW;
  t.Q = out_c > 8 ? 2 : 1;
  // Output rows narrower than 8 pixels: as many pixels per row as there are (the idle slots'
  // FMAs were as many as the used ones on DepthNet's 2x4 bottleneck planes).
  t.P = out_w >= 12 ? 16 : out_w > 4 ? 8 : out_w > 2 ? 4 : out_w > 1 ? 2 : 1;
  t.R = out_h >= 4 ? 4 : (out_h >= 2 ? 2 : 1);
  // Upconvolutions (the input gradient of a k = 2s conv, e.g. 4x4 stride 2: every pixel takes
  // the same KH/SH x KW/SW of the KH x KW taps): each pixel has few FMAs per loaded weight, so
  // more pixels and fewer channels per invocation. Q1 R8 took 0.67-0.92 of the Q2 R4 time on
  // DepthNet's 512->256 and 64->32 layers; it did not help 3x3 or 7x7 stride 2 (0.99-1.08).
  if (transposed && c.SH * c.SW > 1 && c.KH % c.SH == 0 && c.KW % c.SW == 0 && out_h >= 8) {
    t.Q = 1;
    t.R = 8;
  }
  if (transposed) {  // tiles aligned to the stride, so that which taps reach a pixel is static
    t.R = std::max<uint32_t>(1, t.R / c.SH) * c.SH;
    t.P = std::max<uint32_t>(1, t.P / c.SW) * c.SW;
  }
  auto geometry = [&] {
    if (!transposed) {
      t.IR = (t.R - 1) * c.SH + (c.KH - 1) * c.DH + 1;
      t.IC = (t.P - 1) * c.SW + (c.KW - 1) * c.DW + 1;
    } else {
      const int64_t reach_h = int64_t(c.KH - 1) * c.DH, reach_w = int64_t(c.KW - 1) * c.DW;
      t.E0H = uint32_t(reach_h + pmod(c.PH - reach_h, c.SH));
      t.E0W = uint32_t(reach_w + pmod(c.PW - reach_w, c.SW));
      t.IR = (t.R - 1 + t.E0H) / c.SH + 1;
      t.IC = (t.P - 1 + t.E0W) / c.SW + 1;
    }
  };
  geometry();
  // Shrink the tile until it fits the register budget.
  for (int tries = 0; tries < 8; ++tries) {
    const bool fits = t.IC <= kMaxTileCols && t.IR <= kMaxTileRows && kk <= 64 &&
                      uint64_t(t.Q) * t.R * t.P * kk <= kMaxUnrolledFmas;
    if (fits) { t.ok = true; break; }
    if (t.Q > 1) t.Q = 1;
    else if (t.P > 8 && t.P / 2 >= (transposed ? c.SW : 1) && (!transposed || (t.P / 2) % c.SW == 0)) t.P /= 2;
    else if (t.R > 1 && (!transposed || (t.R / 2) % c.SH == 0) && t.R / 2 >= 1) t.R /= 2;
    else break;
    geometry();
  }
  if (!t.ok) return t;
  const uint32_t ch_groups = div_up(out_c, 8 * t.Q);
  t.SG = ch_groups % 4 == 0 ? 4 : ch_groups % 2 == 0 ? 2 : 1;  // never an idle subgroup
  t.ocwgs = ch_groups / t.SG;
  t.groups_x = div_up(out_w, t.P);
  t.groups_y = div_up(out_h, t.R);
  t.name = std::string("direct") + (transposed ? "-t" : "") + " q" + std::to_string(t.Q) + " r" +
           std::to_string(t.R) + " p" + std::to_string(t.P) + " sg" + std::to_string(t.SG);
  return t;
}

// ---- conv2d_pixel_lanes: tile choice ----------------------------------------------------

// Forward passes with at most this many output channels put output columns on the lanes.
constexpr uint32_t kPixelLanesMaxOc = 4;

struct PixelTile {
  bool ok = false;
  uint32_t R = 8, PJ = 2, SG = 1, IR = 0;
  uint32_t groups_x = 0, groups_y = 0;
  std::string name;
};

PixelTile pixel_tile(const ConvPush& c) {
  PixelTile t;
  const uint32_t kk = c.KH * c.KW;
  if (c.OC > kPixelLanesMaxOc || kk > 64) return t;
  t.PJ = c.OW > 8 ? 2 : 1;
  t.R = c.OH >= 8 ? 8 : c.OH >= 4 ? 4 : c.OH >= 2 ? 2 : 1;
  auto rows = [&] { return (t.R - 1) * c.SH + (c.KH - 1) * c.DH + 1; };
  while (t.R > 1 && (uint64_t(c.OC) * t.R * t.PJ * kk > kMaxUnrolledFmas || rows() > kMaxTileRows)) t.R /= 2;
  t.IR = rows();
  if (t.IR > kMaxTileRows) return t;
  const uint32_t subgroups_x = div_up(c.OW, 8 * t.PJ);
  t.SG = subgroups_x >= 4 ? 4 : subgroups_x >= 2 ? 2 : 1;
  t.groups_x = div_up(subgroups_x, t.SG);
  t.groups_y = div_up(c.OH, t.R);
  t.ok = true;
  t.name = "pixel-lanes oc" + std::to_string(c.OC) + " r" + std::to_string(t.R) + " pj" + std::to_string(t.PJ) +
           " sg" + std::to_string(t.SG);
  return t;
}

// ---- conv2d_column_quads: tile choice ---------------------------------------------------

// Forward passes with at most this many output channels (32 on rows of 8 quads or more) and
// input and output rows of 4-multiples put quads of output columns on the lanes. Against
// conv2d_pixel_lanes and conv2d_direct on the DepthNet and MotionNet layers at 384x128 (batch
// 4): 0.3-0.4 of the time for 4-10 input channels at full resolution, 0.8-0.9 for 16-34
// channels with 8-16 outputs; 24-32 outputs 0.6-0.9 on rows of 32 and more, slower on shorter
// rows and from 64 outputs on (conv2d_direct's lanes are all busy there).
constexpr uint32_t kQuadMaxOc = 16;
constexpr uint32_t kQuadWideMaxOc = 32;
constexpr uint32_t kQuadTMaxDyChannels = 32;  // the input gradient's other case: few dy channels
constexpr uint32_t kQuadAccumulators = 128;  // OCN * R * 4 per invocation (64 and 256: no faster)

struct QuadTile {
  bool ok = false;
  uint32_t OCN = 4, R = 8, SG = 1, IR = 0, E = 0, QB = 0;
  uint32_t groups_x = 0, groups_y = 0, oc_groups = 0;
  std::string name;
};

QuadTile quad_tile(const ConvPush& c) {
  QuadTile t;
  const bool few = c.OC <= kQuadMaxOc || (c.OC <= kQuadWideMaxOc && c.OW / 4 >= 8);
  if (!few || c.W % 4 != 0 || c.OW % 4 != 0 || c.KH * c.KW > 64 || c.SW > 4) return t;
  t.OCN = std::min<uint32_t>(c.OC, 4);
  t.R = kQuadAccumulators / (4 * t.OCN);
  while (t.R > 1 && t.R / 2 >= c.OH) t.R /= 2;
  t.IR = (t.R - 1) * c.SH + (c.KH - 1) * c.DH + 1;
  t.E = uint32_t(pmod(-int64_t(c.PW), 4));
  t.QB = div_up(t.E + 3 * c.SW + (c.KW - 1) * c.DW + 1, 4);
  if (t.IR > kMaxTileRows || t.QB > 16) return t;
  const uint32_t quads = c.OW / 4;
  t.SG = quads >= 32 ? 4 : quads >= 16 ? 2 : 1;
  t.groups_x = div_up(quads, 8 * t.SG);
  t.groups_y = div_up(c.OH, t.R);
  t.oc_groups = div_up(c.OC, t.OCN);
  t.ok = true;
  t.name = "column-quads oc" + std::to_string(t.OCN) + " r" + std::to_string(t.R) + " sg" + std::to_string(t.SG);
  return t;
}

int64_t floor_div(int64_t a, int64_t b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }

// The input gradient's twin: quads (SW = 2: octets) of dx columns on the lanes, for at most
// kQuadMaxOc input channels (the decoders' upconvolutions to few channels and the input
// gradients of the few-channel convs), or more where dy has at most kQuadTMaxDyChannels and
// the rows are wide (FlowNet's dense layers into 2-32 channels).
struct QuadTileT {
  bool ok = false;
  uint32_t OCN = 4, R = 8, SG = 1, IR = 0, QB = 0, EW = 0;
  int32_t OFFH = 0, OFFW = 0, QOFF = 0;
  uint32_t groups_x = 0, groups_y = 0, c_groups = 0;
  std::string name;
};

QuadTileT quad_tile_transposed(const ConvPush& c) {
  QuadTileT t;
  const uint32_t bw = 4 * c.SW;
  // More dx channels where dy has few (a short sum per output for conv2d_direct's channel
  // lanes) and the rows hold a subgroup of column blocks (docs/kernels.md, column quads).
  const bool few = c.C <= kQuadMaxOc || (c.OC <= kQuadTMaxDyChannels && c.W / bw >= 8);
  if (!few || c.DH != 1 || c.DW != 1 || c.SH > 2 || c.SW > 2 || c.W % bw != 0 || c.OW % 4 != 0 ||
      c.KH * c.KW > 64 || c.PH < 0 || c.PW < 0)
    return t;
  t.OCN = std::min<uint32_t>(c.C, 4);
  // R a multiple of SH, so that which taps reach a row of the tile is the same in every tile.
  t.R = std::min(kQuadAccumulators / (bw * t.OCN), div_up(c.H, c.SH) * c.SH);
  t.R = std::max<uint32_t>(c.SH, t.R / c.SH * c.SH);
  t.OFFH = int32_t(floor_div(int64_t(c.PH) - c.KH + 1, c.SH));
  t.IR = uint32_t(floor_div(int64_t(t.R) - 1 + c.PH, c.SH) - t.OFFH + 1);
  t.OFFW = int32_t(floor_div(int64_t(c.PW) - c.KW + 1, c.SW));
  t.EW = uint32_t(pmod(t.OFFW, 4));
  t.QOFF = int32_t(floor_div(int64_t(t.OFFW) - t.EW, 4));
  const int64_t last = floor_div(int64_t(bw) - 1 + c.PW, c.SW) - t.OFFW + t.EW;
  t.QB = uint32_t(last / 4 + 1);
  if (t.IR > kMaxTileRows || t.QB > 8) return t;
  const uint32_t blocks = c.W / bw;
  t.SG = blocks >= 32 ? 4 : blocks >= 16 ? 2 : 1;
  t.groups_x = div_up(blocks, 8 * t.SG);
  t.groups_y = div_up(c.H, t.R);
  t.c_groups = div_up(c.C, t.OCN);
  t.ok = true;
  t.name = "column-quads-t oc" + std::to_string(t.OCN) + " r" + std::to_string(t.R) + " sg" + std::to_string(t.SG);
  return t;
}

bool grid_fits(Context& ctx, uint32_t x, uint32_t y) {
  const auto& lim = ctx.limits().maxComputeWorkGroupCount;
  return x <= lim[0] && y <= lim[1];
}

// Batch images per dispatch so that the z dimension (images x per-image groups) fits.
uint32_t images_per_dispatch(Context& ctx, uint32_t per_image) {
  return std::max<uint32_t>(1, ctx.limits().maxComputeWorkGroupCount[2] / std::max<uint32_t>(1, per_image));
}

// The lanes8 kernels read their two inputs through R32F texel buffers where both fit the
// texel limits (on lavapipe an 8-lane texel fetch is one gather, a storage-buffer load a
// per-lane loop: 1.2-1.5x faster on the FlowNet decoder layers, the same elsewhere), else
// through storage buffers (also forced with EPC_CONV_SSBO=1). Same arithmetic, same bits.
bool use_texel(Context& ctx, const Tensor& a, const Tensor& b) {
  return !detail::env_flag("EPC_CONV_SSBO") && texel_buffer_fits(ctx, a, TexelFormat::R32F) &&
         texel_buffer_fits(ctx, b, TexelFormat::R32F);
}

// The texel kernels' accumulating epilogues read the outputs they add to through a texel view
// of dst (one gather per 8 lanes on lavapipe, where a storage-buffer load is a per-lane loop;
// each element is read, then written, by one invocation). Without accumulation the kernel never
// reads that binding and `stand_in`, a view the pass binds anyway, fills it: only an
// accumulating pass needs dst to fit a view.
bool accumulate_view_fits(Context& ctx, const Tensor& dst, uint32_t flags, TexelFormat f) {
  return (flags & kAccumulate) == 0 || texel_buffer_fits(ctx, dst, f);
}
Binding accumulate_view(const Tensor& dst, uint32_t flags, const Tensor& stand_in, TexelFormat f) {
  return {(flags & kAccumulate) != 0 ? dst : stand_in, Access::Read, f};
}

// A grid of workgroups per image (generic kernels: x pixels, y channel groups; pixel lanes and
// column quads: x column groups, y row groups; per_image z groups each, e.g. channel groups),
// once per batch of images that fits the z limit of the grid.
void record_image_grid(Graph& g, const char* op, const Kernel& k, const std::vector<Binding>& bindings, const ConvPush& c,
                       uint32_t flags, std::array<uint32_t, 2> groups, const OpCost& cost, uint32_t per_image = 1) {
  const uint32_t per = images_per_dispatch(g.ctx(), per_image);
  for (uint32_t n0 = 0; n0 < c.N; n0 += per) {
    ConvPush push = c;
    push.flags = flags;
    push.n0 = n0;
    const uint32_t images = std::min(per, c.N - n0);
    const double share = double(images) / c.N;
    g.rec().dispatch(op, k, bindings, push, {groups[0], groups[1], images * per_image},
                     {cost.flops * share, cost.bytes * share});
  }
}

// Forward (transposed = false) or backward data (true) through conv2d_direct.
void record_direct(Graph& g, const DirectTile& t, const ConvPush& c, bool transposed, const Tensor& src,
                   const Tensor& w, const Tensor& bias, const Tensor& dst, uint32_t flags, const char* op,
                   OpCost cost) {
  const DirectSpec spec{.local = 8 * t.SG, .Q = t.Q, .R = t.R, .P = t.P, .window = window_of(c), .SG = t.SG,
                        .transposed = transposed, .IR = t.IR, .IC = t.IC, .E0H = t.E0H, .E0W = t.E0W,
                        .accumulate = (flags & kAccumulate) != 0};
  const bool texel = use_texel(g.ctx(), src, w) && accumulate_view_fits(g.ctx(), dst, flags, TexelFormat::R32F);
  const TexelFormat f = texel ? TexelFormat::R32F : TexelFormat::None;
  const Kernel& k = texel ? g.ctx().kernels().get("conv2d_direct_texel", 5, spec, binding_bits({0, 1, 4}))
                          : g.ctx().kernels().get("conv2d_direct", 4, spec);
  std::vector<Binding> bindings = {{src, Access::Read, f},
                                   {w, Access::Read, f},
                                   {bias.defined() ? bias : w, Access::Read},
                                   {dst, (flags & kAccumulate) ? Access::ReadWrite : Access::Write}};
  if (texel) bindings.push_back(accumulate_view(dst, flags, src, f));
  record_image_grid(g, op, k, bindings, c, flags, {t.groups_x, t.groups_y}, cost, t.ocwgs);
}

// Forward through conv2d_pixel_lanes (input and weights as texel buffers).
void record_pixel_lanes(Graph& g, const PixelTile& t, const ConvPush& c, const Tensor& x, const Tensor& w,
                        const Tensor& bias, const Tensor& y, uint32_t flags, const char* op, OpCost cost) {
  const PixelLanesSpec spec{.local = 8 * t.SG, .OCN = c.OC, .R = t.R, .PJ = t.PJ, .window = window_of(c),
                            .SG = t.SG, .IR = t.IR, .accumulate = (flags & kAccumulate) != 0};
  const Kernel& k = g.ctx().kernels().get("conv2d_pixel_lanes", 5, spec, binding_bits({0, 1, 4}));
  const std::vector<Binding> bindings = {{x, Access::Read, TexelFormat::R32F},
                                         {w, Access::Read, TexelFormat::R32F},
                                         {bias.defined() ? bias : w, Access::Read},
                                         {y, (flags & kAccumulate) ? Access::ReadWrite : Access::Write},
                                         accumulate_view(y, flags, x, TexelFormat::R32F)};
  record_image_grid(g, op, k, bindings, c, flags, {t.groups_x, t.groups_y}, cost);
}

// Forward through conv2d_column_quads (input as an RGBA32F texel buffer, output as vec4s).
bool column_quads_fit(Context& ctx, const Tensor& x, const Tensor& y) {
  return !detail::env_flag("EPC_CONV_SSBO") && texel_buffer_fits(ctx, x, TexelFormat::RGBA32F) &&
         y.offset_in_storage() % 16 == 0;
}

struct PackPush {  // PackPush of shaders/conv2d_pack_weights.comp
  uint32_t groups_of, inner, KK, OCN, row, total, outer_stride, inner_stride;
};

// w [OC,C,KK] in the column-quads layout [groups of OCN][inner][OCN*KK rounded up to 4]: the
// forward groups output channels (inner = C), the input gradient input channels (inner = OC).
Tensor pack_weights(Graph& g, const ConvPush& c, const Tensor& w, uint32_t ocn, bool transposed) {
  const uint32_t kk = c.KH * c.KW, row = div_up(ocn * kk, 4) * 4;
  const uint32_t grouped = transposed ? c.C : c.OC, inner = transposed ? c.OC : c.C;
  const PackPush pp{grouped, inner, kk, ocn, row, div_up(grouped, ocn) * inner * row,
                    transposed ? kk : c.C * kk, transposed ? c.C * kk : kk};
  Tensor packed = g.alloc(Shape{int64_t(pp.total)}, "conv2d.packed_weights");
  const bool texel = detail::texel_inputs(g.ctx(), {w});
  g.rec().dispatch("conv2d_pack_weights", detail::io_kernel(g.ctx(), "conv2d_pack_weights", 2, texel, {0}),
                   {detail::io_input(w, texel), {packed, Access::Write}},
                   pp, detail::grid(pp.total / 4), {0.0, 8.0 * pp.total});
  return packed;
}

void record_column_quads(Graph& g, const QuadTile& t, const ConvPush& c, const Tensor& x, const Tensor& w,
                         const Tensor& bias, const Tensor& y, uint32_t flags, const char* op, OpCost cost) {
  const Tensor packed = pack_weights(g, c, w, t.OCN, false);
  const ColumnQuadsSpec spec{.local = 8 * t.SG, .OCN = t.OCN, .R = t.R, .KH = c.KH, .KW = c.KW, .SH = c.SH,
                             .SW = c.SW, .IR = t.IR, .E = t.E, .QB = t.QB,
                             .accumulate = (flags & kAccumulate) != 0, .DH = c.DH, .DW = c.DW};
  const Kernel& k = g.ctx().kernels().get("conv2d_column_quads", 5, spec, binding_bits({0, 1, 4}));
  const std::vector<Binding> bindings = {{x, Access::Read, TexelFormat::RGBA32F},
                                         {packed, Access::Read, TexelFormat::RGBA32F},
                                         {bias.defined() ? bias : w, Access::Read},
                                         {y, (flags & kAccumulate) ? Access::ReadWrite : Access::Write},
                                         accumulate_view(y, flags, x, TexelFormat::RGBA32F)};
  record_image_grid(g, op, k, bindings, c, flags, {t.groups_x, t.groups_y}, cost, t.oc_groups);
}

// Input gradient through conv2d_column_quads_bwd_data (dy as an RGBA32F texel buffer).
void record_column_quads_t(Graph& g, const QuadTileT& t, const ConvPush& c, const Tensor& dy, const Tensor& w,
                           const Tensor& dx, uint32_t flags, const char* op, OpCost cost) {
  const Tensor packed = pack_weights(g, c, w, t.OCN, true);
  const ColumnQuadsTSpec spec{.local = 8 * t.SG, .OCN = t.OCN, .R = t.R, .KH = c.KH, .KW = c.KW, .SH = c.SH,
                              .SW = c.SW, .OFFH = t.OFFH, .IR = t.IR, .OFFW = t.OFFW, .QB = t.QB,
                              .accumulate = (flags & kAccumulate) != 0, .PH = uint32_t(c.PH),
                              .PW = uint32_t(c.PW), .EW = t.EW, .QOFF = t.QOFF};
  const Kernel& k = g.ctx().kernels().get("conv2d_column_quads_bwd_data", 4, spec, binding_bits({0, 1, 3}));
  const std::vector<Binding> bindings = {{dy, Access::Read, TexelFormat::RGBA32F},
                                         {packed, Access::Read, TexelFormat::RGBA32F},
                                         {dx, (flags & kAccumulate) ? Access::ReadWrite : Access::Write},
                                         accumulate_view(dx, flags, dy, TexelFormat::RGBA32F)};
  record_image_grid(g, op, k, bindings, c, flags, {t.groups_x, t.groups_y}, cost, t.c_groups);
}

// Generic kernels: grid x over pixels (capped: the kernels stride), y over channels, z images.
uint32_t generic_groups_x(int64_t pixels) {
  return uint32_t(std::clamp<int64_t>((pixels + kLocal - 1) / kLocal, 1, 65535));
}

void check_generic_grid(Context& ctx, uint32_t y, const char* op) {
  if (y > ctx.limits().maxComputeWorkGroupCount[1])
    throw Error(std::string(op) + ": " + std::to_string(y) + " channel groups exceed the device's workgroup count limit");
}

// ---- conv2d_bwd_weight_direct: tile choice ------------------------------------------------

struct WeightTile {
  bool ok = false;
  uint32_t OCB = 0, P = 8, KYL = 0, IC = 0, RS = 1, groups_x = 0, groups_y = 0;
  std::string name;
};

WeightTile weight_tile(const ConvPush& c) {
  WeightTile t;
  // Few input channels: spread the kernel rows over the lanes too, so that lanes are not idle:
  // below 8 channels, and for kernels of 5 rows and more below 16 where that fills more of the
  // last group of 8 lanes (MotionNet's 9-channel 7x7 layer: 63 of 64 lanes against 9 of 16,
  // 8.3 -> 3.6 ms at batch 4; 3x3 kernels were slower so).
  const bool fuller = c.C < 16 && c.KH >= 5 && div_up(c.C * c.KH, 8) < c.KH * div_up(c.C, 8);
  t.KYL = (c.KH > 1 && (c.C < 8 || fuller)) ? 1 : 0;
  const uint32_t rows_per_lane = t.KYL ? 1 : c.KH;
  const uint32_t per_oc = rows_per_lane * c.KW;
  const uint32_t max_ocb = std::min<uint32_t>(kMaxWeightOcBlock, kMaxWeightAccumulators / per_oc);
  if (max_ocb == 0) return t;
  const uint32_t blocks = div_up(c.OC, max_ocb);
  // Blocks of a multiple of 8 channels (or a power of two below 8), so that few pipelines
  // serve all layer widths.
  const uint32_t want = div_up(c.OC, blocks);
  t.OCB = want <= 8 ? (want <= 1 ? 1 : want <= 2 ? 2 : want <= 4 ? 4 : 8) : std::min(max_ocb, div_up(want, 8) * 8);
  // Rows narrower than the step's P pixels: RS rows per step, as many as the x registers allow
  // (the same terms in the same order: the idle slots added zeros).
  t.RS = c.OW <= 1 ? 8 : c.OW <= 2 ? 4 : c.OW <= 4 ? 2 : 1;
  auto x_columns = [&] { return (t.P / t.RS - 1) * c.SW + (c.KW - 1) * c.DW + 1; };
  while (t.RS > 1 && t.RS * rows_per_lane * x_columns() > kMaxWeightXRegisters) t.RS /= 2;
  t.IC = x_columns();
  if (t.IC > 64 || c.KH * c.KW > 64) return t;
  t.groups_x = div_up(c.C * (t.KYL ? c.KH : 1), 8);
  t.groups_y = blocks;
  t.ok = true;
  t.name = "direct ocb" + std::to_string(t.OCB) + " p" + std::to_string(t.P) + (t.KYL ? " ky-lanes" : "") +
           (t.RS > 1 ? " rows" + std::to_string(t.RS) : "");
  return t;
}

// Rows (n, oy) per split and the number of splits of the K = N*OH*OW reduction: enough
// workgroups (`target`), each split at least `min_rows` rows long, the partial buffer bounded;
// and, where one invocation loops `row_ticks` times per row (the lanes8 and generic kernels),
// at most kMaxLoopIterations loop iterations per invocation, past the partial bound if need be
// (lavapipe ends an invocation's loops after 65,535 iterations: docs/kernels.md).
std::pair<uint32_t, uint32_t> weight_splits(const ConvPush& c, uint32_t tiles, int64_t total, uint32_t target,
                                            uint32_t min_rows, uint32_t row_ticks) {
  const uint32_t rows = c.N * c.OH;
  uint32_t splits = div_up(target, std::max<uint32_t>(1, tiles));
  splits = std::min(splits, std::max<uint32_t>(1, rows / std::max<uint32_t>(1, min_rows)));
  splits = uint32_t(std::min<int64_t>(splits, std::max<int64_t>(1, kMaxPartialFloats / total)));
  if (row_ticks > 0) {
    if (row_ticks > detail::kMaxLoopIterations)
      throw Error("conv2d_bwd_weight: output rows of " + std::to_string(c.OW) +
                  " pixels are longer than one invocation may loop over on every device");
    splits = std::max(splits, div_up(int64_t(rows) * row_ticks, detail::kMaxLoopIterations));
  }
  splits = std::clamp<uint32_t>(splits, 1, std::min<uint32_t>(65535, std::max<uint32_t>(1, rows)));
  const uint32_t split_rows = div_up(rows, splits);
  return {split_rows, div_up(rows, split_rows)};
}

// ---- conv2d_tiled*: tile choice ----------------------------------------------------------

struct TiledTile {
  bool ok = false;
  uint32_t T = 0, BM = 0, BN = 0, BK = kTiledBK, TM = 0, TN = 0;
};

// The phases of the tiled backward data (conv2d_tiled_bwd_data.comp): taps per phase, their
// kernel-row / column steps and output-row / column steps.
struct TiledPhases {
  uint32_t NTY, NTX, TSY, TSX, OSY, OSX;
};

struct TiledSpec {  // shaders/common/conv2d_tiled.glsl and conv2d_tiled*.comp
  TiledTile tile;     // T (constant 0, also the local size), BM, BN, BK, TM, TN
  uint32_t KH = 0, KW = 0;
  std::optional<TiledPhases> phases;  // conv2d_tiled_bwd_data only
  std::vector<uint32_t> constants() const {
    std::vector<uint32_t> w = spec_words(tile.T, tile.BM, tile.BN, tile.BK, tile.TM, tile.TN, KH, KW);
    if (phases) {
      const TiledPhases& p = *phases;
      for (uint32_t v : {p.NTY, p.NTX, p.TSY, p.TSX, p.OSY, p.OSX}) w.push_back(v);
    }
    return w;
  }
};

// Double-buffered A and B tiles, one vec4 of padding per k row (common/conv2d_tiled.glsl).
uint32_t tiled_shared_bytes(const TiledTile& t) { return 2 * t.BK * ((t.BM / 4 + 1) + (t.BN / 4 + 1)) * 16; }

// The tile table of the tiled kernels, for every pass: M (GEMM rows: the pass's output
// channels) picks the tile height BM, the smallest power of two from 8 to 128 covering M, and
// with it the micro-tile and local size; N (GEMM columns) only narrows the tile when it is
// small (weight gradients of few input channels):
//   BM  TM  local  invocation grid  BN (TN = 8 | TN = 4, when N <= the narrow BN)
//   128  8   256     16 x 16          128 | 64
//    64  8   128      8 x 16          128 | 64
//    32  4   128      8 x 16          128 | 64
//    16  4   128      4 x 32          256 | 128
//     8  4   128      2 x 64            - | 256
// Local sizes are multiples of 64, so whole subgroups on every device (8..128 lanes). A tile
// beyond the device's local-size or shared-memory limits gives way to the narrow one (TN = 4),
// then to smaller, then to larger BM; bm64 with TN = 8 (128 invocations, 12.5 KiB) is within
// the Vulkan minimum limits, so every device runs one of them.
TiledTile tiled_tile(Context& ctx, uint32_t M, uint32_t N) {
  const VkPhysicalDeviceLimits& lim = ctx.limits();
  uint32_t want = 8;
  while (want < M && want < 128) want *= 2;
  std::vector<uint32_t> order;
  for (uint32_t bm = want; bm >= 8; bm /= 2) order.push_back(bm);
  for (uint32_t bm = want * 2; bm <= 128; bm *= 2) order.push_back(bm);
  for (uint32_t bm : order) {
    TiledTile t;
    t.BM = bm;
    t.TM = bm >= 64 ? 8 : 4;
    t.T = bm == 128 ? 256 : 128;
    const uint32_t ct = t.T / (bm / t.TM);  // invocation columns
    for (uint32_t tn : {(bm > 8 && N > 4 * ct) ? 8u : 4u, 4u}) {
      t.TN = tn;
      t.BN = ct * tn;
      if (t.T <= lim.maxComputeWorkGroupInvocations && t.T <= lim.maxComputeWorkGroupSize[0] &&
          tiled_shared_bytes(t) <= lim.maxComputeSharedMemorySize) {
        t.ok = true;
        return t;
      }
    }
  }
  return {};
}

std::string tiled_name(const TiledTile& t) {
  return "tiled bm" + std::to_string(t.BM) + " bn" + std::to_string(t.BN) + " bk" + std::to_string(t.BK) + " t" +
         std::to_string(t.TM) + "x" + std::to_string(t.TN);
}

// ---- the kernel plan: which kernel, which tile, which grid --------------------------------

enum class Impl { Direct, Tiled, Generic };

struct Plan {
  Impl impl = Impl::Generic;
  DirectTile direct;                // lanes8, forward and backward data
  PixelTile pixel;                  // lanes8, forward with few output channels (texel inputs)
  QuadTile quads;                   // lanes8, forward with few output channels and 4-multiple rows
  QuadTileT quads_t;                // lanes8, backward data with few input channels and 4-multiple rows
  WeightTile weight;                // lanes8, backward weight
  TiledSpec tiled;                  // tiled: tile and specialization constants
  uint32_t gx = 1, gy = 1, gz = 1;  // tiled: grid
  uint32_t split_rows = 0, splits = 0;  // backward weight
  std::string name;
};

uint32_t gcd_u32(uint32_t a, uint32_t b) { return b == 0 ? a : gcd_u32(b, a % b); }

// The tiled kernels for one pass, or false (plan untouched) when the device limits refuse.
bool plan_tiled(Context& ctx, Conv2dPass pass, const ConvPush& c, Plan& plan) {
  const auto& count = ctx.limits().maxComputeWorkGroupCount;
  // Tests lower the x limit (EPC_CONV_MAX_GROUPS_X) to reach the wrap of pixel tiles into z.
  uint32_t max_x = count[0];
  if (const char* s = std::getenv("EPC_CONV_MAX_GROUPS_X"); s && *s)
    max_x = std::clamp<uint32_t>(uint32_t(std::strtoul(s, nullptr, 10)), 1, count[0]);
  const uint32_t kk = c.KH * c.KW;
  TiledTile t;
  uint32_t gx = 1, gy = 1, gz = 1;
  std::optional<TiledPhases> phases;
  // Pixel tiles along x, wrapping into z (the shaders index tile z * gridx + x).
  auto pixel_grid = [&](int64_t pixels) {
    if (pixels + t.BN >= (int64_t(1) << 32)) return false;  // 32-bit pixel indices in the shaders
    const int64_t tiles = (pixels + t.BN - 1) / t.BN;
    gx = uint32_t(std::min<int64_t>(tiles, max_x));
    gz = div_up(tiles, gx);
    return true;
  };
  switch (pass) {
    case Conv2dPass::Forward: {
      t = tiled_tile(ctx, c.OC, c.N * c.OH * c.OW);
      if (!t.ok || !pixel_grid(int64_t(c.N) * c.OH * c.OW)) return false;
      gy = div_up(c.OC, t.BM);
      break;
    }
    case Conv2dPass::BackwardData: {
      // Phase split by (iy mod SH, ix mod SW); the largest phase (0, 0) sizes the grid.
      const int64_t pixels = int64_t(c.N) * div_up(c.H, c.SH) * div_up(c.W, c.SW);
      t = tiled_tile(ctx, c.C, uint32_t(std::min<int64_t>(pixels, UINT32_MAX)));
      if (!t.ok || !pixel_grid(pixels)) return false;
      gy = c.SH * c.SW * div_up(c.C, t.BM);
      const uint32_t gy_ = gcd_u32(c.SH, c.DH), gx_ = gcd_u32(c.SW, c.DW);
      const uint32_t tsy = c.SH / gy_, tsx = c.SW / gx_;
      phases = TiledPhases{div_up(c.KH, tsy), div_up(c.KW, tsx), tsy, tsx, c.DH / gy_, c.DW / gx_};
      break;
    }
    case Conv2dPass::BackwardWeight: {
      t = tiled_tile(ctx, c.OC, c.C * kk);
      if (!t.ok) return false;
      gx = div_up(c.C * kk, t.BN);
      gy = div_up(c.OC, t.BM);
      const auto [rows, splits] = weight_splits(c, gx * gy, int64_t(c.OC) * c.C * kk, kTiledTargetWorkgroups,
                                                std::max(kMinSplitRows, div_up(kTiledMinSplitPixels, c.OW)), 0);
      plan.split_rows = rows;
      plan.splits = gz = splits;
      break;
    }
    case Conv2dPass::BackwardBias:
      return false;
  }
  if (gx > count[0] || gy > count[1] || gz > count[2]) return false;
  plan.impl = Impl::Tiled;
  plan.tiled = TiledSpec{.tile = t, .KH = c.KH, .KW = c.KW, .phases = phases};
  plan.gx = gx;
  plan.gy = gy;
  plan.gz = gz;
  plan.name = tiled_name(t);
  return true;
}

// The one place that picks the kernel of a pass from the context's kernel variant and the shape.
Plan plan_pass(Context& ctx, Conv2dPass pass, const ConvPush& c) {
  Plan plan;
  plan.name = "generic";
  if (pass == Conv2dPass::BackwardBias) {
    plan.name = "bias";
    return plan;
  }
  switch (ctx.kernel_variant()) {
    case KernelVariant::Lanes8:
      if (pass == Conv2dPass::BackwardWeight) {
        const WeightTile t = weight_tile(c);
        if (t.ok && grid_fits(ctx, t.groups_x, t.groups_y)) {
          plan.impl = Impl::Direct;
          plan.weight = t;
          plan.name = t.name;
        }
      } else {
        const DirectTile t = direct_tile(c, pass == Conv2dPass::BackwardData);
        if (t.ok && grid_fits(ctx, t.groups_x, t.groups_y)) {
          plan.impl = Impl::Direct;
          plan.direct = t;
          plan.name = t.name;
        }
        // Few output channels: lanes over columns, where the tensors fit the texel limits
        // (record_forward checks; conv2d_direct stays the plan's fallback).
        const PixelTile pt = pass == Conv2dPass::Forward ? pixel_tile(c) : PixelTile{};
        if (plan.impl == Impl::Direct && pt.ok && grid_fits(ctx, pt.groups_x, pt.groups_y) &&
            !detail::env_flag("EPC_CONV_SSBO")) {
          plan.pixel = pt;
          plan.name = pt.name;
        }
        // Few output channels and rows of 4-multiples: lanes over quads of columns
        // (EPC_CONV_NO_QUADS=1 leaves them to the kernels above, for A/B runs).
        const QuadTile qt = pass == Conv2dPass::Forward ? quad_tile(c) : QuadTile{};
        if (plan.impl == Impl::Direct && qt.ok && grid_fits(ctx, qt.groups_x, qt.groups_y) &&
            !detail::env_flag("EPC_CONV_SSBO") && !detail::env_flag("EPC_CONV_NO_QUADS")) {
          plan.quads = qt;
          plan.name = qt.name;
        }
        const QuadTileT qtt = pass == Conv2dPass::BackwardData ? quad_tile_transposed(c) : QuadTileT{};
        if (plan.impl == Impl::Direct && qtt.ok && grid_fits(ctx, qtt.groups_x, qtt.groups_y) &&
            !detail::env_flag("EPC_CONV_SSBO") && !detail::env_flag("EPC_CONV_NO_QUADS")) {
          plan.quads_t = qtt;
          plan.name = qtt.name;
        }
      }
      break;
    case KernelVariant::Tiled:
      plan_tiled(ctx, pass, c, plan);
      break;
    case KernelVariant::Generic:
      break;
  }
  if (pass == Conv2dPass::BackwardWeight && plan.impl != Impl::Tiled) {
    const int64_t total = int64_t(c.OC) * c.C * c.KH * c.KW;
    const uint32_t tiles = plan.impl == Impl::Direct ? plan.weight.groups_x * plan.weight.groups_y
                                                      : uint32_t(std::clamp<int64_t>((total + 63) / 64, 1, 65535));
    // Per output row an invocation loops over its column steps (lanes8: P columns each; generic: one).
    const uint32_t row_ticks = plan.impl == Impl::Direct ? 1 + div_up(c.OW, plan.weight.P) : 1 + c.OW;
    std::tie(plan.split_rows, plan.splits) =
        weight_splits(c, tiles, total, kTargetWorkgroups, kMinSplitRows, row_ticks);
  }
  if (pass == Conv2dPass::BackwardWeight) plan.name += " splits" + std::to_string(plan.splits);
  return plan;
}

void record_tiled(Graph& g, const Plan& plan, const char* shader, const char* op, const ConvPush& c, uint32_t flags,
                  const std::vector<Binding>& bindings, OpCost cost) {
  const Kernel& k = g.ctx().kernels().get(shader, uint32_t(bindings.size()), plan.tiled);
  ConvPush push = c;
  push.flags = flags;
  push.split_rows = plan.split_rows;
  push.splits = plan.splits;
  g.rec().dispatch(op, k, bindings, push, {plan.gx, plan.gy, plan.gz}, cost);
}

// ---- tensors larger than one binding: batch slices -------------------------------------

uint64_t gcd_u64(uint64_t a, uint64_t b) { return b == 0 ? a : gcd_u64(b, a % b); }

// Images per slice of a pass so that each of its batched tensors (x, y, dx, dy: [N, ...]) fits
// one storage binding (max_storage_binding) and every slice starts at an offset the device can
// bind as a storage buffer (a slice that is no texel-aligned view takes the storage-buffer
// kernels: use_texel); N when all of them fit. Slicing the batch leaves every output image the same
// computation (forward, input gradient: the same bits); the weight and bias gradients then
// sum the slices' partial results in slice order.
uint32_t images_per_slice(Context& ctx, uint32_t N, std::initializer_list<const Tensor*> batched, const char* op) {
  const VkDeviceSize limit = max_storage_binding(ctx);
  const uint64_t align = ctx.limits().minStorageBufferOffsetAlignment;
  bool fit = true;
  uint64_t image_bytes = 0, step = 1;
  for (const Tensor* t : batched) {
    if (!t->defined()) continue;
    fit = fit && t->bytes() <= limit;
    const uint64_t per = t->bytes() / N;
    image_bytes = std::max(image_bytes, per);
    const uint64_t need = align / gcd_u64(per, align);  // images whose bytes are a multiple of align
    step = step / gcd_u64(step, need) * need;
  }
  if (fit) return N;
  const uint64_t per_slice = limit / image_bytes / step * step;
  if (per_slice == 0)
    throw BindingRangeError(std::string(op) + ": " + std::to_string(step) + " image(s) of " + format_bytes(image_bytes) +
                            " are more than one storage binding may be on this device (" + format_bytes(limit) +
                            "); reduce the image size or the channels");
  return uint32_t(std::min<uint64_t>(per_slice, N));
}

// Images [n0, n0 + count) of t [N, ...] as a view (undefined stays undefined).
Tensor images(const Tensor& t, uint32_t N, uint32_t n0, uint32_t count) {
  if (!t.defined()) return t;
  std::vector<int64_t> dims = t.shape().dims();
  const int64_t per = t.numel() / N;
  dims[0] = count;
  return Tensor::view(t, int64_t(n0) * per, Shape(dims),
                      t.name() + "[" + std::to_string(n0) + ":" + std::to_string(n0 + count) + "]");
}

// Calls pass(cs, n0, count) for slices of at most `per` images (cs: c with N = count).
template <class Pass>
void for_each_slice(const ConvPush& c, uint32_t per, Pass pass) {
  for (uint32_t n0 = 0; n0 < c.N; n0 += per) {
    ConvPush cs = c;
    cs.N = std::min(per, c.N - n0);
    pass(cs, n0, cs.N);
  }
}

// ---- the four passes --------------------------------------------------------------------

// The profiler's row name of a pass: the op, and with EPC_PROFILE_SHAPES set also the layer
// shape, so that `--profile` tables break the convolutions down by layer.
std::string profile_name(const char* op, const ConvPush& c) {
  if (!detail::profile_shapes()) return op;
  char s[128];
  std::snprintf(s, sizeof s, "%s %ux%us%u %u->%u %ux%u", op, c.KH, c.KW, c.SH, c.C, c.OC, c.OH, c.OW);
  return s;
}

// Stride-1, dilation-1 3x3 passes: the shapes Winograd's transforms serve (conv2d_winograd).
bool is_winograd_shape(const ConvPush& c) {
  return c.KH == 3 && c.KW == 3 && c.SH == 1 && c.SW == 1 && c.DH == 1 && c.DW == 1 && c.PH <= 2 && c.PW <= 2;
}

// The forward pass, or the input gradient as the conv of dy with the turned kernel (padding 2 - P).
detail::WinogradPass winograd_pass(const ConvPush& c, bool input_gradient, uint32_t flags) {
  if (!input_gradient) return {c.N, c.C, c.H, c.W, c.OC, c.OH, c.OW, c.PH, c.PW, false, flags, c.slope};
  return {c.N, c.OC, c.OH, c.OW, c.C, c.H, c.W, 2 - c.PH, 2 - c.PW, true, flags, 0.0f};
}

// The input transform a Winograd forward pass made, which its weight gradient can read again.
struct WinogradInput {
  Tensor u;
  uint32_t m = 0;
};

// activation: kLeakyRelu (y = leaky_relu(conv + b) with c.slope), kRelu or 0; not with accumulate.
WinogradInput record_forward(Graph& g, const ConvPush& c, const Tensor& x, const Tensor& w, const Tensor& b,
                             const Tensor& y, bool accumulate, uint32_t activation = 0) {
  if (const uint32_t per = images_per_slice(g.ctx(), c.N, {&x, &y}, "conv2d"); per < c.N) {
    for_each_slice(c, per, [&](const ConvPush& cs, uint32_t n0, uint32_t n) {
      record_forward(g, cs, images(x, c.N, n0, n), w, b, images(y, c.N, n0, n), accumulate, activation);
    });
    return {};
  }
  const OpCost cost{2 * conv_macs(c), double(x.bytes() + w.bytes() + y.bytes() * (accumulate ? 2 : 1) +
                                             (b.defined() ? b.bytes() : 0))};
  const uint32_t flags = (b.defined() ? kHasBias : 0) | (accumulate ? kAccumulate : 0) | activation;
  if (is_winograd_shape(c) && use_texel(g.ctx(), x, x) && accumulate_view_fits(g.ctx(), y, flags, TexelFormat::R32F)) {
    const detail::WinogradPass wp = winograd_pass(c, false, flags);
    if (const uint32_t m = detail::winograd_tile(g.ctx(), wp))
      return {detail::record_winograd(g, wp, m, x, w, b, y, profile_name("conv2d", c).c_str(), cost.flops), m};
  }
  const Plan plan = plan_pass(g.ctx(), Conv2dPass::Forward, c);
  if (plan.impl == Impl::Direct) {
    if (plan.quads.ok && column_quads_fit(g.ctx(), x, y) && accumulate_view_fits(g.ctx(), y, flags, TexelFormat::RGBA32F))
      record_column_quads(g, plan.quads, c, x, w, b, y, flags, profile_name("conv2d", c).c_str(), cost);
    else if (plan.pixel.ok && use_texel(g.ctx(), x, w) && accumulate_view_fits(g.ctx(), y, flags, TexelFormat::R32F))
      record_pixel_lanes(g, plan.pixel, c, x, w, b, y, flags, profile_name("conv2d", c).c_str(), cost);
    else
      record_direct(g, plan.direct, c, false, x, w, b, y, flags, profile_name("conv2d", c).c_str(), cost);
    return {};
  }
  const std::vector<Binding> bindings = {{x, Access::Read}, {w, Access::Read}, {b.defined() ? b : w, Access::Read},
                                         {y, accumulate ? Access::ReadWrite : Access::Write}};
  if (plan.impl == Impl::Tiled) {
    record_tiled(g, plan, "conv2d_tiled", "conv2d", c, flags, bindings, cost);
    return {};
  }
  const uint32_t gy = div_up(c.OC, kGenericOcBlock);
  check_generic_grid(g.ctx(), gy, "conv2d");
  const Kernel& k = g.ctx().kernels().get("conv2d", 4, GenericSpec{.OCB = kGenericOcBlock});
  record_image_grid(g, "conv2d", k, bindings, c, flags, {generic_groups_x(int64_t(c.OH) * c.OW), gy}, cost);
  return {};
}

void record_backward_data(Graph& g, const ConvPush& c, const Tensor& dy, const Tensor& w, const Tensor& dx,
                          bool accumulate) {
  if (const uint32_t per = images_per_slice(g.ctx(), c.N, {&dy, &dx}, "conv2d_bwd_data"); per < c.N) {
    for_each_slice(c, per, [&](const ConvPush& cs, uint32_t n0, uint32_t n) {
      record_backward_data(g, cs, images(dy, c.N, n0, n), w, images(dx, c.N, n0, n), accumulate);
    });
    return;
  }
  const OpCost cost{2 * conv_macs(c), double(dy.bytes() + w.bytes() + dx.bytes() * (accumulate ? 2 : 1))};
  const uint32_t flags = accumulate ? kAccumulate : 0;
  if (is_winograd_shape(c) && use_texel(g.ctx(), dy, dy) && accumulate_view_fits(g.ctx(), dx, flags, TexelFormat::R32F)) {
    const detail::WinogradPass wp = winograd_pass(c, true, flags);
    if (const uint32_t m = detail::winograd_tile(g.ctx(), wp)) {
      detail::record_winograd(g, wp, m, dy, w, Tensor(), dx, profile_name("conv2d_bwd_data", c).c_str(), cost.flops);
      return;
    }
  }
  const Plan plan = plan_pass(g.ctx(), Conv2dPass::BackwardData, c);
  if (plan.impl == Impl::Direct) {
    if (plan.quads_t.ok && column_quads_fit(g.ctx(), dy, dx) &&
        accumulate_view_fits(g.ctx(), dx, flags, TexelFormat::RGBA32F))
      record_column_quads_t(g, plan.quads_t, c, dy, w, dx, flags, profile_name("conv2d_bwd_data", c).c_str(), cost);
    else
      record_direct(g, plan.direct, c, true, dy, w, Tensor(), dx, flags, profile_name("conv2d_bwd_data", c).c_str(),
                    cost);
    return;
  }
  const std::vector<Binding> bindings = {{dy, Access::Read}, {w, Access::Read},
                                         {dx, accumulate ? Access::ReadWrite : Access::Write}};
  if (plan.impl == Impl::Tiled) {
    record_tiled(g, plan, "conv2d_tiled_bwd_data", "conv2d_bwd_data", c, flags, bindings, cost);
    return;
  }
  check_generic_grid(g.ctx(), c.C, "conv2d_bwd_data");
  const Kernel& k = g.ctx().kernels().get("conv2d_bwd_data", 3);
  record_image_grid(g, "conv2d_bwd_data", k, bindings, c, flags, {generic_groups_x(int64_t(c.H) * c.W), c.C}, cost);
}

// Winograd where it pays (reading the forward's input transform `fwd` when it has the same
// tile); otherwise every variant writes one slice per split of a partial buffer, which
// sum_splits (reduce.hpp) adds into dw in split order; the direct kernel with a single split
// writes dw itself.
void record_backward_weight(Graph& g, const ConvPush& c, const Tensor& dy, const Tensor& x, const Tensor& dw,
                            bool accumulate, const WinogradInput& fwd = {}) {
  if (const uint32_t per = images_per_slice(g.ctx(), c.N, {&dy, &x}, "conv2d_bwd_weight"); per < c.N) {
    for_each_slice(c, per, [&](const ConvPush& cs, uint32_t n0, uint32_t n) {
      record_backward_weight(g, cs, images(dy, c.N, n0, n), images(x, c.N, n0, n), dw, accumulate || n0 > 0);
    });
    return;
  }
  if (is_winograd_shape(c) && use_texel(g.ctx(), dy, x)) {
    const detail::WinogradPass wp = winograd_pass(c, false, 0);
    if (const uint32_t m = detail::winograd_weight_tile(g.ctx(), wp)) {
      detail::record_winograd_weight_grad(g, wp, m, dy, x, fwd.m == m ? fwd.u : Tensor(), dw, accumulate,
                                          profile_name("conv2d_bwd_weight", c).c_str(), 2 * conv_macs(c));
      return;
    }
  }
  const int64_t total = int64_t(c.OC) * c.C * c.KH * c.KW;
  const Plan plan = plan_pass(g.ctx(), Conv2dPass::BackwardWeight, c);
  // The pass's pipeline first, then the partial buffer, the reduction's pipeline (texel inputs
  // where the buffer takes them) and the two dispatches.
  const Kernel* k = nullptr;
  std::array<uint32_t, 3> groups{};
  TexelFormat f = TexelFormat::None;
  if (plan.impl == Impl::Direct) {
    const WeightTile& t = plan.weight;
    const WeightDirectSpec spec{
        .local = 8, .OCB = t.OCB, .P = t.P, .window = window_of(c), .KYL = t.KYL, .IC = t.IC, .RS = t.RS};
    if (use_texel(g.ctx(), dy, x)) {
      f = TexelFormat::R32F;
      k = &g.ctx().kernels().get("conv2d_bwd_weight_direct_texel", 3, spec, binding_bits({0, 1}));
    } else {
      k = &g.ctx().kernels().get("conv2d_bwd_weight_direct", 3, spec);
    }
    groups = {t.groups_x, t.groups_y, plan.splits};
  } else if (plan.impl == Impl::Tiled) {
    k = &g.ctx().kernels().get("conv2d_tiled_bwd_weight", 3, plan.tiled);
    groups = {plan.gx, plan.gy, plan.gz};
  } else {
    k = &g.ctx().kernels().get("conv2d_bwd_weight", 3);
    groups = {uint32_t(std::clamp<int64_t>((total + kLocal - 1) / kLocal, 1, 65535)), 1, plan.splits};
  }
  // The direct kernel with one split writes (or adds to) dw itself: the same adds as
  // sum_splits' copy, one dispatch fewer.
  const bool into_dw = plan.impl == Impl::Direct && plan.splits == 1;
  Tensor part = into_dw ? dw : g.alloc(Shape{int64_t(plan.splits) * total}, dw.name() + ".partial");
  ConvPush push = c;
  push.flags = into_dw && accumulate ? kAccumulate : 0;
  push.split_rows = plan.split_rows;
  push.splits = plan.splits;
  g.rec().dispatch(profile_name("conv2d_bwd_weight", c), *k,
                   {{dy, Access::Read, f}, {x, Access::Read, f}, {part, push.flags != 0 ? Access::ReadWrite : Access::Write}},
                   push, groups, {2 * conv_macs(c), double(dy.bytes() + x.bytes() + part.bytes())});
  if (!into_dw) detail::sum_splits(g, "conv2d_bwd_weight_reduce", part, plan.splits, dw, accumulate);
}

// Partial sums over splits of the output rows, then the split-K reduction kernel.
void record_backward_bias(Graph& g, const ConvPush& c, const Tensor& dy, const Tensor& db, bool accumulate) {
  if (const uint32_t per = images_per_slice(g.ctx(), c.N, {&dy}, "conv2d_bwd_bias"); per < c.N) {
    for_each_slice(c, per, [&](const ConvPush& cs, uint32_t n0, uint32_t n) {
      record_backward_bias(g, cs, images(dy, c.N, n0, n), db, accumulate || n0 > 0);
    });
    return;
  }
  const uint32_t rows = c.N * c.OH;
  const uint32_t splits = std::clamp<uint32_t>(div_up(kTargetBiasInvocations, c.OC), 1, std::max<uint32_t>(1, rows / 2));
  ConvPush push = c;
  push.flags = 0;
  push.split_rows = div_up(rows, splits);
  push.splits = div_up(rows, push.split_rows);
  Tensor part = g.alloc(Shape{int64_t(push.splits) * c.OC}, db.name() + ".partial");
  const bool texel = detail::texel_inputs(g.ctx(), {dy});
  const Kernel& k1 = detail::io_kernel(g.ctx(), "conv2d_bwd_bias", 2, texel, {0});
  g.rec().dispatch("conv2d_bwd_bias", k1, {detail::io_input(dy, texel), {part, Access::Write}}, push,
                   {uint32_t(std::clamp<int64_t>(div_up(int64_t(push.splits) * c.OC, kLocal), 1, 4096)), 1, 1},
                   {double(dy.numel()), double(dy.bytes() + part.bytes())});
  detail::sum_splits(g, "conv2d_bwd_bias_reduce", part, push.splits, db, accumulate);
}

void check_bias(const Tensor& b, const Shape& x, const Shape& w, const Conv2dParams& p) {
  if (b.defined() && (b.shape().rank() != 1 || b.shape()[0] != w[0]))
    throw Error("conv2d: bias " + b.shape().str() + " does not match the " + std::to_string(w[0]) +
                " output channels (" + conv_desc(x, w, p) + ")");
}

void check_tensor(const Tensor& t, const Shape& want, const char* what, const Shape& x, const Shape& w,
                  const Conv2dParams& p) {
  if (!t.defined()) throw Error(std::string("conv2d: ") + what + " is undefined (" + conv_desc(x, w, p) + ")");
  if (t.shape() != want)
    throw Error(std::string("conv2d: ") + what + " '" + t.name() + "' is " + t.shape().str() + ", expected " +
                want.str() + " (" + conv_desc(x, w, p) + ")");
}

}  // namespace

Shape conv2d_output_shape(const Shape& x, const Shape& w, const Conv2dParams& p) {
  if (x.rank() != 4 || w.rank() != 4)
    throw Error("conv2d: input must be [N,C,H,W] and weight [OC,C,KH,KW]; got " + conv_desc(x, w, p));
  if (x[1] != w[1])
    throw Error("conv2d: input has " + std::to_string(x[1]) + " channels but weight expects " + std::to_string(w[1]) +
                " (" + conv_desc(x, w, p) + ")");
  if (p.stride_h < 1 || p.stride_w < 1 || p.dilation_h < 1 || p.dilation_w < 1 || p.pad_h < 0 || p.pad_w < 0)
    throw Error("conv2d: stride and dilation must be >= 1 and padding >= 0 (" + conv_desc(x, w, p) + ")");
  const int64_t eh = int64_t(p.dilation_h) * (w[2] - 1) + 1, ew = int64_t(p.dilation_w) * (w[3] - 1) + 1;
  const int64_t hp = x[2] + 2 * int64_t(p.pad_h), wp = x[3] + 2 * int64_t(p.pad_w);
  if (x.numel() == 0 || w.numel() == 0 || hp < eh || wp < ew)
    throw Error("conv2d: no output pixel fits: the kernel spans " + std::to_string(eh) + "x" + std::to_string(ew) +
                " but the padded input is " + std::to_string(hp) + "x" + std::to_string(wp) + " (" +
                conv_desc(x, w, p) + ")");
  return Shape{x[0], w[0], (hp - eh) / p.stride_h + 1, (wp - ew) / p.stride_w + 1};
}

namespace detail {

void conv2d_pass(Graph& g, Conv2dPass pass, const Shape& xs, const Shape& ws, const Conv2dParams& p,
                 const Conv2dPassArgs& a) {
  Graph::OpScope scope(g, "conv2d");
  const Shape ys = conv2d_output_shape(xs, ws, p);
  const ConvPush c = make_push(xs, ws, ys, p);
  switch (pass) {
    case Conv2dPass::Forward:
      check_tensor(a.x, xs, "input", xs, ws, p);
      check_tensor(a.w, ws, "weight", xs, ws, p);
      check_bias(a.b, xs, ws, p);
      check_tensor(a.out, ys, "output", xs, ws, p);
      record_forward(g, c, a.x, a.w, a.b, a.out, a.accumulate);
      break;
    case Conv2dPass::BackwardData:
      check_tensor(a.dy, ys, "output gradient", xs, ws, p);
      check_tensor(a.w, ws, "weight", xs, ws, p);
      check_tensor(a.out, xs, "input gradient", xs, ws, p);
      record_backward_data(g, c, a.dy, a.w, a.out, a.accumulate);
      break;
    case Conv2dPass::BackwardWeight:
      check_tensor(a.dy, ys, "output gradient", xs, ws, p);
      check_tensor(a.x, xs, "input", xs, ws, p);
      check_tensor(a.out, ws, "weight gradient", xs, ws, p);
      record_backward_weight(g, c, a.dy, a.x, a.out, a.accumulate);
      break;
    case Conv2dPass::BackwardBias:
      check_tensor(a.dy, ys, "output gradient", xs, ws, p);
      check_tensor(a.out, Shape{ws[0]}, "bias gradient", xs, ws, p);
      record_backward_bias(g, c, a.dy, a.out, a.accumulate);
      break;
  }
}

std::string conv2d_variant(Context& ctx, Conv2dPass pass, const Shape& xs, const Shape& ws, const Conv2dParams& p) {
  const Shape ys = conv2d_output_shape(xs, ws, p);
  const ConvPush c = make_push(xs, ws, ys, p);
  if (pass != Conv2dPass::BackwardBias && is_winograd_shape(c) &&
      !env_flag("EPC_CONV_SSBO")) {  // the tensors' texel-view fit is assumed, as at the benchmark sizes
    const WinogradPass wp = winograd_pass(c, pass == Conv2dPass::BackwardData, 0);
    if (const uint32_t m = pass == Conv2dPass::BackwardWeight ? winograd_weight_tile(ctx, wp) : winograd_tile(ctx, wp))
      return "winograd F(" + std::to_string(m) + "x" + std::to_string(m) + ")";
  }
  return plan_pass(ctx, pass, c).name;
}

}  // namespace detail

namespace {

// The activation a conv can apply in its epilogue.
struct ConvActivation {
  Unary kind;
  float slope = 0.0f;  // LeakyRelu
};

// conv2d, with the activation applied in its epilogue when given.
Tensor conv2d_impl(Graph& g, const Tensor& x, const Tensor& w, const Tensor& b, const Conv2dParams& p,
                   std::optional<ConvActivation> act) {
  const bool leaky = act && act->kind == Unary::LeakyRelu;
  const char* op = !act ? "conv2d" : leaky ? "conv2d_leaky_relu" : "conv2d_relu";
  Graph::OpScope scope(g, op);
  detail::require_defined(op, "input", x);
  detail::require_defined(op, "weight", w);
  if (leaky && !(act->slope > 0.0f && act->slope <= 1.0f))
    throw Error(std::string(op) + ": the negative slope must be in (0, 1], got " + std::to_string(act->slope));
  const Shape out = conv2d_output_shape(x.shape(), w.shape(), p);
  check_bias(b, x.shape(), w.shape(), p);
  ConvPush c = make_push(x.shape(), w.shape(), out, p);
  c.slope = leaky ? act->slope : 0.0f;
  if (act) detail::unary_bwd_kernel(g.ctx(), act->kind);  // before recording
  Tensor y = g.alloc(out, std::string(op) + "(" + x.name() + ")");
  WinogradInput wino = record_forward(g, c, x, w, b, y, false, !act ? 0 : leaky ? kLeakyRelu : kRelu);
  if (!w.requires_grad()) wino = {};  // kept alive only for the weight gradient
  if (g.needs_grad({x, w, b})) {
    g.record_backward(op, {y}, [=](Graph& gg) {
      Tensor dy = gg.grad(y);
      if (act) {  // dy * f'(z), read off y (y > 0 exactly where z > 0): unary_bwd's bits
        Tensor dz = gg.alloc(out, std::string(op) + ".dz");
        detail::record_unary_bwd(gg, leaky ? "leaky_relu_bwd" : "relu_bwd", act->kind, c.slope, 0.0f, y, y, dy, dz,
                                 false, {double(y.numel()), 3.0 * double(y.bytes())});
        dy = dz;
      }
      if (x.requires_grad()) {
        const GradTarget dx = gg.grad_target(x);
        record_backward_data(gg, c, dy, w, dx.grad, dx.accumulate);
      }
      if (w.requires_grad()) {
        const GradTarget dw = gg.grad_target(w);
        record_backward_weight(gg, c, dy, x, dw.grad, dw.accumulate, wino);
      }
      if (b.defined() && b.requires_grad()) {
        const GradTarget db = gg.grad_target(b);
        record_backward_bias(gg, c, dy, db.grad, db.accumulate);
      }
    });
  }
  return y;
}

}  // namespace

Tensor conv2d(Graph& g, const Tensor& x, const Tensor& w, const Tensor& b, const Conv2dParams& p) {
  return conv2d_impl(g, x, w, b, p, std::nullopt);
}

Tensor conv2d_leaky_relu(Graph& g, const Tensor& x, const Tensor& w, const Tensor& b, const Conv2dParams& p,
                         float negative_slope) {
  return conv2d_impl(g, x, w, b, p, ConvActivation{Unary::LeakyRelu, negative_slope});
}

Tensor conv2d_relu(Graph& g, const Tensor& x, const Tensor& w, const Tensor& b, const Conv2dParams& p) {
  return conv2d_impl(g, x, w, b, p, ConvActivation{Unary::Relu});
}

}  // namespace epc::ops
