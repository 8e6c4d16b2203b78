#include "engine/ops/warp.hpp"

#include <cstdio>
#include <cstdlib>

#include "engine/context.hpp"
#include "engine/kernel.hpp"
#include "engine/ops/elementwise.hpp"
#include "engine/ops/op_common.hpp"

namespace epc::ops {
namespace {

using detail::div_up;
using detail::u32;

struct SamplePush {  // SamplePush of shaders/common/sample.glsl
  uint32_t N, C, H, W, Ho, Wo, runs, accumulate, hdr, count, bx, by;
};
static_assert(sizeof(SamplePush) == 48);

// Block of the tiled forward (grid_sample_tile.comp): L columns x RB rows of output pixels.
struct SampleTile {
  uint32_t L = 16, RB = 2;
};
SampleTile sample_tile() {
  SampleTile t;
  if (const char* s = std::getenv("EPC_WARP_TUNE")) std::sscanf(s, "%u,%u", &t.L, &t.RB);
  return t;
}

// ---- specialization constants of the kernels ----------------------------------------------

struct SampleSpec {  // shaders/common/grid_sample.glsl: grid_sample.comp, grid_sample_texel.comp
  bool flow = false;   // FLOW: coordinates are p + flow
  bool valid = false;  // VALID: binding 3 receives the validity mask
  bool vec4 = false;   // VEC4: Ho * Wo % 4 == 0 (LIST: Wo % 4 == 0)
  bool list = false;   // LIST: the blocks the tiled kernel left, listed in binding 4
  SampleTile block;    // L, RB: LIST's blocks
  bool pix1 = false;   // PIX1: one pixel per invocation
  std::vector<uint32_t> constants() const { return spec_words(flow, valid, vec4, list, block.L, block.RB, pix1); }
};
struct TileSpec {  // shaders/common/grid_sample_tile.glsl: grid_sample_tile.comp, grid_sample_tile_texel.comp
  bool flow = false, valid = false;
  SampleTile block;  // L, RB
  bool bwd = false;  // BWD: the coordinate gradient
  std::vector<uint32_t> constants() const { return spec_words(flow, valid, block.L, block.RB, bwd); }
};
struct CoordsBwdSpec {  // shaders/common/grid_sample_bwd_coords.glsl
  bool flow = false, vec4 = false, list = false;
  SampleTile block;  // L, RB: LIST's blocks
  bool pix1 = false;
  std::vector<uint32_t> constants() const { return spec_words(flow, vec4, list, block.L, block.RB, pix1); }
};
struct PrepSpec {  // shaders/grid_sample_bwd_prep.comp
  bool coalesced = false;  // COALESCED: a workgroup's invocations read consecutive vec4s
  std::vector<uint32_t> constants() const { return spec_words(coalesced); }
};
constexpr uint32_t kPrepFloats = 64;  // PREP_FLOATS: floats per invocation of grid_sample_bwd_prep.comp
struct ImageBwdSpec {  // shaders/grid_sample_bwd_image.comp
  bool flow = false, pix1 = false;
  std::vector<uint32_t> constants() const { return spec_words(flow, pix1); }
};
struct CountSpec {  // shaders/grid_sample_bwd_count.comp
  bool flow = false;
  bool fill = false;  // FILL: fill the lists (pass 3) instead of counting
  std::vector<uint32_t> constants() const { return spec_words(flow, fill); }
};
struct ScanSpec {  // shaders/grid_sample_bwd_scan.comp
  uint32_t phase = 0;  // PHASE: 0 chunk sums, 1 their scan, 2 the chunks' rescans
  std::vector<uint32_t> constants() const { return spec_words(phase); }
};
constexpr uint32_t kScanChunk = 64;  // SCAN_CHUNK: counts per chunk of grid_sample_bwd_scan.comp
struct TransposeSpec {  // shaders/grid_sample_bwd_transpose.comp
  bool vec4 = false;  // VEC4: P % 4 == 0
  std::vector<uint32_t> constants() const { return spec_words(vec4); }
};
struct GatherSpec {  // shaders/grid_sample_bwd_gather.comp
  uint32_t CB = 8;  // CB: channels per pass over a list (multiple of 4)
  std::vector<uint32_t> constants() const { return spec_words(CB); }
};

// Image gradient under lanes8: the gather over inverse tap lists (grid_sample_bwd_gather.comp),
// or the fixed-point atomic scatter (grid_sample_bwd_image.comp) where the lists' 32-bit
// indices would overflow or EPC_WARP_SCATTER is set (A/B and tests); the tiled and generic
// variants always scatter. Both give the same fixed-point sums.
uint32_t gather_channels() {  // channels per walk over a list (multiple of 4)
  const char* s = std::getenv("EPC_WARP_GATHER_CB");
  const int v = s ? std::atoi(s) : 0;
  return v >= 4 && v <= 32 && v % 4 == 0 ? uint32_t(v) : 8u;
}
bool use_scatter(const Tensor& image, const Tensor& coords) {
  const int64_t taps = 4 * coords.shape()[0] * coords.shape()[2] * coords.shape()[3];
  const int64_t pixels = image.shape()[0] * image.shape()[2] * image.shape()[3];
  if (2 * taps + 1 > int64_t(UINT32_MAX) || pixels + 1 > int64_t(UINT32_MAX)) return true;
  // The gather's scan adds its chunk counts in one invocation (grid_sample_bwd_scan.comp, phase
  // 1): past the loop budget (op_common.hpp, kMaxLoopIterations) it takes the scatter instead.
  if (div_up(pixels + 1, kScanChunk) > detail::kMaxLoopIterations) return true;
  return detail::env_flag("EPC_WARP_SCATTER");
}

// The sampling kernels read the image and the coordinates through uniform texel buffers where
// the device takes both tensors in the given formats, else (or with EPC_WARP_SSBO=1: A/B and
// tests) through storage buffers. Same results bit for bit.
bool use_texel(const Context& ctx, const Tensor& image, TexelFormat image_format, const Tensor& coords,
               TexelFormat coords_format) {
  return !detail::env_flag("EPC_WARP_SSBO") && texel_buffer_fits(ctx, image, image_format) &&
         texel_buffer_fits(ctx, coords, coords_format);
}
// A sampling kernel and its first two bindings (image, coordinates).
struct SampleKernel {
  const Kernel* kernel;
  Binding image, coords;
};
// The tiled kernel: grid_sample_tile_texel.comp (both RGBA32F) or grid_sample_tile.comp.
SampleKernel tile_kernel(Graph& g, const Tensor& image, const Tensor& coords, const TileSpec& spec) {
  const TexelFormat f = TexelFormat::RGBA32F;
  if (use_texel(g.ctx(), image, f, coords, f))
    return {&g.ctx().kernels().get("grid_sample_tile_texel", 5, spec, binding_bits({0, 1})), {image, Access::Read, f},
            {coords, Access::Read, f}};
  return {&g.ctx().kernels().get("grid_sample_tile", 5, spec), {image, Access::Read}, {coords, Access::Read}};
}

// The general kernel: grid_sample_texel.comp (image R32F, coordinates RGBA32F when vec4, else
// R32F) or grid_sample.comp.
SampleKernel general_kernel(Graph& g, const Tensor& image, const Tensor& coords, const SampleSpec& spec) {
  const TexelFormat fi = TexelFormat::R32F, fc = spec.vec4 ? TexelFormat::RGBA32F : TexelFormat::R32F;
  if (use_texel(g.ctx(), image, fi, coords, fc))
    return {&g.ctx().kernels().get("grid_sample_texel", 5, spec, binding_bits({0, 1})), {image, Access::Read, fi},
            {coords, Access::Read, fc}};
  return {&g.ctx().kernels().get("grid_sample", 5, spec), {image, Access::Read}, {coords, Access::Read}};
}

// The coordinate gradient's general kernel: grid_sample_bwd_coords_texel.comp (image and
// coordinates R32F) or grid_sample_bwd_coords.comp.
SampleKernel coords_bwd_kernel(Graph& g, const Tensor& image, const Tensor& coords, const CoordsBwdSpec& spec) {
  const TexelFormat f = TexelFormat::R32F;
  if (use_texel(g.ctx(), image, f, coords, f))
    return {&g.ctx().kernels().get("grid_sample_bwd_coords_texel", 5, spec, binding_bits({0, 1})),
            {image, Access::Read, f}, {coords, Access::Read, f}};
  return {&g.ctx().kernels().get("grid_sample_bwd_coords", 5, spec), {image, Access::Read}, {coords, Access::Read}};
}

Tensor sample(Graph& g, const Tensor& image, const Tensor& coords, Tensor* valid, bool flow) {
  const char* op = flow ? "flow_warp" : "grid_sample";
  const char* what = flow ? "flow" : "coords";
  Graph::OpScope scope(g, op);
  detail::require_defined(op, "image", image);
  detail::require_defined(op, what, coords);
  const Shape& si = image.shape();
  const Shape& sc = coords.shape();
  const std::string shapes = "image " + si.str() + ", " + what + " " + sc.str();
  if (si.rank() != 4 || sc.rank() != 4)
    throw Error(std::string(op) + ": image must be [N,C,H,W] and " + what + " [N,2,H,W]; got " + shapes);
  if (sc[1] != 2) throw Error(std::string(op) + ": " + what + " must have 2 channels (x, y); got " + shapes);
  if (sc[0] != si[0]) throw Error(std::string(op) + ": batch sizes differ: " + shapes);
  if (flow && (sc[2] != si[2] || sc[3] != si[3]))
    throw Error(std::string(op) + ": flow must have the image's height and width; got " + shapes);
  const Shape out{si[0], si[1], sc[2], sc[3]};
  u32(out.numel(), op);
  u32(image.numel() * 2 + 4, op);
  u32(coords.numel(), op);

  SamplePush push{};
  push.N = u32(si[0], op);
  push.C = u32(si[1], op);
  push.H = u32(si[2], op);
  push.W = u32(si[3], op);
  push.Ho = u32(sc[2], op);
  push.Wo = u32(sc[3], op);
  const int64_t P = sc[2] * sc[3];
  // Kernel variant (kernel_variant.hpp). lanes8 (lavapipe): per-invocation runs and blocks of
  // outputs, the tiled kernels where widths allow, the image gradient as a gather over inverse
  // tap lists. tiled and generic (GPUs; none of these kernels uses a subgroup operation that
  // depends on the subgroup size): the general kernels with one output pixel per invocation
  // (PIX1: consecutive invocations, consecutive pixels) for every pixel, and the image
  // gradient as the fixed-point integer atomic scatter (docs/kernels.md, "GPU kernels"). The
  // sampling and coordinate-gradient arithmetic per pixel and the image gradient's integer
  // sums are the same on every path: the same bits.
  const bool per_pixel = g.ctx().kernel_variant() != KernelVariant::Lanes8;
  const uint32_t R = per_pixel ? 1 : 4;  // output pixels per invocation of the general kernels
  push.runs = div_up(P, R);
  const bool vec4 = !per_pixel && P % 4 == 0;
  const auto groups = detail::grid(int64_t(push.runs) * push.N);

  Tensor y = g.alloc(out, std::string(op) + "(" + image.name() + ", " + coords.name() + ")");
  Tensor v;
  if (valid) v = g.alloc(Shape{si[0], 1, sc[2], sc[3]}, std::string(op) + ".valid(" + coords.name() + ")");
  const OpCost cost{8.0 * double(out.numel()),
                    double(image.bytes() + coords.bytes() + y.bytes()) + (valid ? double(v.bytes()) : 0.0)};
  const bool va = valid != nullptr;
  const bool tiled = !per_pixel && si[3] % 4 == 0 && sc[3] % 4 == 0;
  if (tiled) {
    // Tiled path; blocks it cannot take go to a list for the general kernel.
    const SampleTile t = sample_tile();
    push.bx = div_up(sc[3], t.L);
    push.by = div_up(sc[2], t.RB);
    const int64_t blocks = int64_t(push.bx) * push.by * push.N;
    u32(blocks + 1, op);
    Tensor list = g.alloc(Shape{blocks + 1}, std::string(op) + ".fallback_blocks");
    fill(g, list, 0.0f);  // the counter list[0] (and the slots) to 0
    const SampleKernel tk = tile_kernel(g, image, coords, TileSpec{.flow = flow, .valid = va, .block = t});
    g.rec().dispatch(op, *tk.kernel,
                     {tk.image, tk.coords, {y, Access::Write}, {valid ? v : y, Access::Write}, {list, Access::ReadWrite}},
                     push, detail::grid(blocks), cost);
    const SampleKernel rest =
        general_kernel(g, image, coords, SampleSpec{.flow = flow, .vec4 = true, .list = true, .block = t});
    // Binding 3 is the general kernel's (writable) validity output, which its list mode leaves
    // alone: bound to y, which this dispatch writes anyway, not to v, which the tiled kernel wrote.
    g.rec().dispatch(std::string(op) + "_fallback", *rest.kernel,
                     {rest.image, rest.coords, {y, Access::ReadWrite}, {y, Access::Read}, {list, Access::Read}},
                     push, detail::grid(blocks), {0, 0});
  } else {
    const SampleKernel fwd =
        general_kernel(g, image, coords, SampleSpec{.flow = flow, .valid = va, .vec4 = vec4, .pix1 = per_pixel});
    g.rec().dispatch(op, *fwd.kernel,
                     {fwd.image, fwd.coords, {y, Access::Write}, {valid ? v : y, Access::Write}, {coords, Access::Read}},
                     push, groups, cost);
  }
  if (valid) *valid = v;

  if (g.needs_grad({image, coords})) {
    g.record_backward(op, {y}, [=](Graph& gg) {
      const Tensor dy = gg.grad(y);
      if (coords.requires_grad()) {
        GradTarget dc = gg.grad_target(coords);
        SamplePush bp = push;
        bp.accumulate = dc.accumulate;
        const std::string name = std::string(op) + "_bwd_" + what;
        const OpCost ccost{16.0 * double(out.numel()), double(image.bytes() + coords.bytes() + dy.bytes())};
        const Access dc_access = dc.accumulate ? Access::ReadWrite : Access::Write;
        if (tiled) {
          // The forward's blocks and window (grid_sample_tile.comp, BWD); the blocks that do
          // not fit go to the general kernel's LIST mode.
          const SampleTile t = sample_tile();
          const int64_t blocks = int64_t(push.bx) * push.by * push.N;
          Tensor list = gg.alloc(Shape{blocks + 1}, name + ".fallback_blocks");
          fill(gg, list, 0.0f);
          const SampleKernel kt = tile_kernel(gg, image, coords, TileSpec{.flow = flow, .block = t, .bwd = true});
          // Binding 2 is the forward's output slot, so the shader can write it: dy is declared
          // ReadWrite, as synchronization validation counts it (the backward only reads it).
          gg.rec().dispatch(name, *kt.kernel,
                            {kt.image, kt.coords, {dy, Access::ReadWrite}, {dc.grad, dc_access}, {list, Access::ReadWrite}},
                            bp, detail::grid(blocks), ccost);
          const SampleKernel kr =
              coords_bwd_kernel(gg, image, coords, CoordsBwdSpec{.flow = flow, .vec4 = true, .list = true, .block = t});
          gg.rec().dispatch(name + "_fallback", *kr.kernel,
                            {kr.image, kr.coords, {dy, Access::Read}, {dc.grad, Access::ReadWrite}, {list, Access::Read}},
                            bp, detail::grid(blocks), {0, 0});
        } else {
          const SampleKernel k =
              coords_bwd_kernel(gg, image, coords, CoordsBwdSpec{.flow = flow, .vec4 = vec4, .pix1 = per_pixel});
          gg.rec().dispatch(name, *k.kernel,
                            {k.image, k.coords, {dy, Access::Read}, {dc.grad, dc_access}, {coords, Access::Read}},
                            bp, groups, ccost);
        }
      }
      if (image.requires_grad()) {
        GradTarget di = gg.grad_target(image);
        const bool scatter = per_pixel || use_scatter(image, coords);
        SamplePush bp = push;
        bp.accumulate = di.accumulate;
        // Fixed-point scale from M = max |dy|: the header word (scatter: after the accumulator).
        Tensor acc = gg.alloc(Shape{scatter ? image.numel() * 2 + 4 : 4}, std::string(op) + ".grad_accumulator");
        bp.hdr = scatter ? uint32_t(image.numel() * 2) : 0u;
        fill(gg, acc, 0.0f);  // +0.0f is all-zero bits
        bp.count = uint32_t(dy.numel());
        const Access dx_access = di.accumulate ? Access::ReadWrite : Access::Write;
        if (scatter) {
          const Kernel& k1 = gg.ctx().kernels().get("grid_sample_bwd_prep", 2, PrepSpec{.coalesced = per_pixel});
          gg.rec().dispatch(std::string(op) + "_bwd_image_max", k1, {{dy, Access::Read}, {acc, Access::ReadWrite}}, bp,
                            detail::grid(div_up(dy.numel(), kPrepFloats)), {double(dy.numel()), double(dy.bytes())});
          const Kernel& k2 =
              gg.ctx().kernels().get("grid_sample_bwd_image", 3, ImageBwdSpec{.flow = flow, .pix1 = per_pixel});
          gg.rec().dispatch(std::string(op) + "_bwd_image", k2,
                            {{coords, Access::Read}, {dy, Access::Read}, {acc, Access::ReadWrite}}, bp, groups,
                            {8.0 * double(out.numel()), double(coords.bytes() + dy.bytes()) + 8.0 * 4.0 * double(out.numel())});
          bp.count = uint32_t(image.numel());
          const Kernel& k3 = gg.ctx().kernels().get("grid_sample_bwd_convert", 2);
          gg.rec().dispatch(std::string(op) + "_bwd_image_convert", k3, {{acc, Access::Read}, {di.grad, dx_access}}, bp,
                            detail::grid(image.numel()), {2.0 * double(image.numel()), double(acc.bytes() + image.bytes())});
        } else {
          // Gather: inverse tap lists (channel-independent, built once from the coordinates),
          // then every image pixel sums its list's contributions for all channels.
          const int64_t NHW = si[0] * si[2] * si[3], taps = 4 * int64_t(push.N) * P;
          Tensor starts = gg.alloc(Shape{NHW + 1}, std::string(op) + ".grad_list_starts");
          Tensor sums = gg.alloc(Shape{int64_t(div_up(NHW + 1, kScanChunk))}, std::string(op) + ".grad_list_chunks");
          Tensor rank = gg.alloc(Shape{taps}, std::string(op) + ".grad_tap_rank");
          Tensor ent = gg.alloc(Shape{2 * taps}, std::string(op) + ".grad_lists");
          fill(gg, starts, 0.0f);
          const auto tap_groups = detail::grid(int64_t(push.N) * P);
          const Kernel& kc = gg.ctx().kernels().get("grid_sample_bwd_count", 4, CountSpec{.flow = flow, .fill = false});
          gg.rec().dispatch(std::string(op) + "_bwd_image_count", kc,
                            {{coords, Access::Read}, {starts, Access::ReadWrite}, {rank, Access::Write}, {ent, Access::Write}},
                            bp, tap_groups, {0, double(coords.bytes() + rank.bytes())});
          SamplePush sp = bp;
          sp.count = u32(NHW + 1, op);
          sp.bx = div_up(NHW + 1, kScanChunk);
          for (uint32_t phase = 0; phase < 3; ++phase) {
            const Kernel& ks = gg.ctx().kernels().get("grid_sample_bwd_scan", 2, ScanSpec{.phase = phase});
            gg.rec().dispatch(std::string(op) + "_bwd_image_scan", ks,
                              {{starts, Access::ReadWrite}, {sums, Access::ReadWrite}}, sp,
                              phase == 1 ? detail::grid(1) : detail::grid(sp.bx), {0, double(starts.bytes())});
          }
          const Kernel& kf = gg.ctx().kernels().get("grid_sample_bwd_count", 4, CountSpec{.flow = flow, .fill = true});
          gg.rec().dispatch(std::string(op) + "_bwd_image_lists", kf,
                            {{coords, Access::Read}, {starts, Access::ReadWrite}, {rank, Access::ReadWrite}, {ent, Access::Write}},
                            bp, tap_groups, {0, double(coords.bytes() + rank.bytes() + ent.bytes())});
          // dy pixel-major (channels padded to 4) and max |dy| into the header.
          const int64_t CQ = (si[1] + 3) / 4;
          Tensor dyt = gg.alloc(Shape{int64_t(push.N) * P * CQ * 4}, std::string(op) + ".grad_dy_pixel_major");
          u32(dyt.numel(), op);
          const Kernel& kt = gg.ctx().kernels().get("grid_sample_bwd_transpose", 3, TransposeSpec{.vec4 = vec4});
          gg.rec().dispatch(std::string(op) + "_bwd_image_transpose", kt,
                            {{dy, Access::Read}, {dyt, Access::Write}, {acc, Access::ReadWrite}}, bp,
                            detail::grid(int64_t(push.N) * push.runs * CQ), {double(dy.numel()), double(dy.bytes() + dyt.bytes())});
          const Kernel& kg = gg.ctx().kernels().get("grid_sample_bwd_gather", 5, GatherSpec{.CB = gather_channels()});
          gg.rec().dispatch(std::string(op) + "_bwd_image", kg,
                            {{starts, Access::Read}, {ent, Access::Read}, {dyt, Access::Read}, {acc, Access::Read},
                             {di.grad, dx_access}},
                            bp, detail::grid(NHW),
                            {8.0 * double(out.numel()), double(dy.bytes() + ent.bytes() + image.bytes())});
        }
      }
    });
  }
  return y;
}

}  // namespace

Tensor grid_sample(Graph& g, const Tensor& image, const Tensor& coords, Tensor* valid) {
  return sample(g, image, coords, valid, false);
}
Tensor flow_warp(Graph& g, const Tensor& image, const Tensor& flow, Tensor* valid) {
  return sample(g, image, flow, valid, true);
}

}  // namespace epc::ops
