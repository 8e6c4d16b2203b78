// smoothness, edge_affinity, motion_smoothness and normal_smoothness. Formulas in
// hmp/smoothness.hpp, hmp/normals.hpp and the shaders' headers; docs/losses.md.
#include "hmp/smoothness.hpp"

#include <cmath>

#include "engine/context.hpp"
#include "engine/kernel.hpp"
#include "engine/ops/op_common.hpp"
#include "engine/ops/reduce.hpp"
#include "engine/ops/tensor_io.hpp"
#include "hmp/losses.hpp"
#include "hmp/normals.hpp"

namespace epc::hmp {
namespace {

using loss_detail::fail;
using ops::detail::describe;
using ops::detail::io_input;
using ops::detail::io_kernel;
using ops::detail::texel_inputs;

Access grad_access(const GradTarget& t) { return t.accumulate ? Access::ReadWrite : Access::Write; }

// motion_smoothness.comp and motion_smoothness_bwd_kappa.comp (common/loss_motion.glsl).
struct PairSmoothnessSpec {
  bool masked = true;     // MASKED: the field is multiplied by the mask S
  bool magnitude = true;  // MAG: with the magnitude term
  bool vec = false;       // VEC: W % 4 == 0
  std::vector<uint32_t> constants() const { return spec_words(masked, magnitude, vec); }
};
struct PairSmoothnessBwdSpec {  // motion_smoothness_bwd_motion.comp
  PairSmoothnessSpec pair;
  uint32_t wrt = 0;  // WRT: 0 the field, 1 the mask
  std::vector<uint32_t> constants() const { return spec_words(pair.masked, pair.magnitude, pair.vec, wrt); }
};
struct PairSmoothnessPush { uint32_t N, Cm, H, W; };  // P of motion_smoothness.comp
static_assert(sizeof(PairSmoothnessPush) == 16);
// P of motion_smoothness_bwd_motion.comp and motion_smoothness_bwd_kappa.comp.
struct PairSmoothnessBwdPush { uint32_t N, Cm, H, W, accumulate; };
static_assert(sizeof(PairSmoothnessBwdPush) == 20);

struct SmoothnessSpec {  // smoothness.comp and smoothness_bwd.comp
  uint32_t order = 1;  // ORDER: 1 or 2
  bool vec = false;    // VEC: W % 4 == 0
  std::vector<uint32_t> constants() const { return spec_words(order, vec); }
};
struct SmoothnessPush { uint32_t N, K, C, H, W; float inv_nx, inv_ny; uint32_t runs; };  // P of smoothness.comp
static_assert(sizeof(SmoothnessPush) == 32);
struct SmoothnessBwdPush {  // P of smoothness_bwd.comp
  uint32_t N, K, C, H, W;
  float inv_nx, inv_ny;
  uint32_t accumulate;
};
static_assert(sizeof(SmoothnessBwdPush) == 32);

struct EdgeAffinitySpec {  // edge_affinity.comp
  Affinity form = Affinity::Exp;  // MODE
  bool vec = false;               // VEC: W % 4 == 0
  std::vector<uint32_t> constants() const { return spec_words(form, vec); }
};
struct EdgeAffinityBwdSpec {  // edge_affinity_bwd.comp
  Affinity form = Affinity::Exp;  // MODE
  std::vector<uint32_t> constants() const { return spec_words(form); }
};
struct EdgeAffinityPush { uint32_t N, H, W; float alpha; };  // P of edge_affinity.comp
static_assert(sizeof(EdgeAffinityPush) == 16);
struct EdgeAffinityBwdPush { uint32_t N, H, W; float alpha; uint32_t accumulate; };  // P of edge_affinity_bwd.comp
static_assert(sizeof(EdgeAffinityBwdPush) == 20);

// motion_smoothness (masked, with the magnitude term) and normal_smoothness (neither).
Tensor pair_smoothness(Graph& g, const Tensor& M, const Tensor& kappa, const Tensor* S, bool magnitude,
                       const char* op) {
  Graph::OpScope scope(g, op);
  const loss_detail::Dims d = loss_detail::dims4(M, op, "field");
  const loss_detail::Dims dk = loss_detail::dims4(kappa, op, "kappa");
  if (dk.n != d.n || dk.c != 2 || dk.h != d.h || dk.w != d.w)
    fail(op, "kappa " + describe(kappa) + " must be [N,2,H,W] for the field " + describe(M));
  if (S) {
    const loss_detail::Dims ds = loss_detail::dims4(*S, op, "mask");
    if (ds.n != d.n || ds.c != 1 || ds.h != d.h || ds.w != d.w)
      fail(op, "mask " + describe(*S) + " must be [N,1,H,W] for the field " + describe(M));
  }
  const bool masked = S != nullptr;
  // The field, kappa and the mask through texel buffers where they fit (engine/ops/tensor_io.hpp);
  // without a mask, binding 2 (unread) takes the field's view.
  const bool texel = texel_inputs(g.ctx(), {M, kappa, masked ? *S : M});
  const Tensor mask = masked ? *S : texel ? M : loss_detail::unused_binding(g);
  const PairSmoothnessSpec spec{.masked = masked, .magnitude = magnitude, .vec = d.w % 4 == 0};
  const Kernel& k = io_kernel(g.ctx(), "motion_smoothness", 4, texel, {0, 1, 2}, spec);
  Tensor out = g.alloc(Shape{int64_t(d.n), 1, int64_t(d.h), int64_t(d.w)}, std::string(op) + "(" + M.name() + ")");
  const PairSmoothnessPush push{d.n, d.c, d.h, d.w};
  const auto groups = loss_detail::run_grid(g, d.n, d.h, d.w, op);
  g.rec().dispatch(op, k, {io_input(M, texel), io_input(kappa, texel), io_input(mask, texel), {out, Access::Write}},
                   push, groups,
                   {14.0 * double(d.numel()), double(M.bytes() + kappa.bytes() + out.bytes() + (masked ? mask.bytes() : 0))});
  if (g.needs_grad({M, kappa, mask})) {
    g.record_backward(op, {out}, [=](Graph& gg) {
      const Tensor gy = gg.grad(out);
      const bool tb = texel && texel_inputs(gg.ctx(), {gy});
      const Tensor mask_b = masked ? mask : tb ? M : loss_detail::unused_binding(gg);
      PairSmoothnessBwdPush bp{d.n, d.c, d.h, d.w, 0};
      for (uint32_t wrt = 0; wrt < 2; ++wrt) {  // the field, then the mask
        const Tensor& t = wrt == 0 ? M : mask;
        if (!t.requires_grad() || (wrt == 1 && !masked)) continue;
        GradTarget dt = gg.grad_target(t);
        bp.accumulate = dt.accumulate;
        const Kernel& kb =
            io_kernel(gg.ctx(), "motion_smoothness_bwd_motion", 5, tb, {0, 1, 2, 3},
                      PairSmoothnessBwdSpec{.pair = spec, .wrt = wrt});
        gg.rec().dispatch(std::string(op) + (wrt == 0 ? "_bwd_field" : "_bwd_mask"), kb,
                          {io_input(M, tb), io_input(kappa, tb), io_input(mask_b, tb), io_input(gy, tb),
                           {dt.grad, grad_access(dt)}},
                          bp, groups, {20.0 * double(d.numel()), double(M.bytes() * 2 + kappa.bytes() + gy.bytes())});
      }
      if (kappa.requires_grad()) {
        GradTarget dt = gg.grad_target(kappa);
        bp.accumulate = dt.accumulate;
        const Kernel& kb = io_kernel(gg.ctx(), "motion_smoothness_bwd_kappa", 4, tb, {0, 1, 2}, spec);
        gg.rec().dispatch(std::string(op) + "_bwd_kappa", kb,
                          {io_input(M, tb), io_input(mask_b, tb), io_input(gy, tb), {dt.grad, grad_access(dt)}},
                          bp, groups, {8.0 * double(d.numel()), double(M.bytes() + gy.bytes() + kappa.bytes())});
      }
    });
  }
  return out;
}

}  // namespace

Tensor smoothness(Graph& g, const Tensor& d, const Tensor& image, int order) {
  const char* op = "smoothness";
  Graph::OpScope scope(g, op);
  const loss_detail::Dims dd = loss_detail::dims4(d, op, "d");
  const loss_detail::Dims di = loss_detail::dims4(image, op, "image");
  if (order != 1 && order != 2) fail(op, "order must be 1 or 2, got " + std::to_string(order));
  if (di.n != dd.n || di.h != dd.h || di.w != dd.w)
    fail(op, "image " + describe(image) + " and d " + describe(d) + " differ in N, H or W");
  if (dd.h < uint32_t(order) + 1 || dd.w < uint32_t(order) + 1)
    fail(op, "d " + describe(d) + " is too small for order " + std::to_string(order) + " (H, W >= order + 1)");
  const uint64_t planes = uint64_t(dd.n) * dd.c;
  const double nx = double(planes) * dd.h * (dd.w - uint32_t(order));
  const double ny = double(planes) * (dd.h - uint32_t(order)) * dd.w;
  const float inv_nx = float(1.0 / nx), inv_ny = float(1.0 / ny);
  const bool vec = dd.w % 4 == 0;
  const uint32_t runs = loss_detail::runs_per_row(dd.w);
  const uint32_t parts = ops::detail::u32(int64_t(planes * dd.h * runs), op);
  const auto groups = loss_detail::run_grid(g, planes, dd.h, dd.w, op);
  const SmoothnessSpec spec{.order = uint32_t(order), .vec = vec};
  const bool texel = texel_inputs(g.ctx(), {d, image});
  const Kernel& k = io_kernel(g.ctx(), "smoothness", 3, texel, {0, 1}, spec);
  Tensor part = g.alloc(Shape{int64_t(parts)}, "smoothness.partial");
  const SmoothnessPush push{dd.n, dd.c, di.c, dd.h, dd.w, inv_nx, inv_ny, runs};
  g.rec().dispatch(op, k, {io_input(d, texel), io_input(image, texel), {part, Access::Write}}, push, groups,
                   {double(dd.numel()) * (8.0 + 6.0 * di.c), double(d.bytes() + image.bytes() * dd.c + part.bytes())});
  Tensor y = ops::sum(g, part);
  if (g.needs_grad({d})) {
    g.record_backward(op, {y}, [=](Graph& gg) {
      GradTarget dt = gg.grad_target(d);
      const Kernel& kb = io_kernel(gg.ctx(), "smoothness_bwd", 4, texel, {0, 1}, spec);
      const SmoothnessBwdPush bp{dd.n, dd.c, di.c, dd.h, dd.w, inv_nx, inv_ny, dt.accumulate};
      gg.rec().dispatch(std::string(op) + "_bwd", kb,
                        {io_input(d, texel), io_input(image, texel), {gg.grad(y), Access::Read},
                         {dt.grad, grad_access(dt)}},
                        bp, groups,
                        {double(dd.numel()) * (16.0 + 12.0 * di.c),
                         double(d.bytes() * (2 + dt.accumulate) + image.bytes() * dd.c)});
    });
  }
  return y;
}

Tensor edge_affinity(Graph& g, const Tensor& E, float alpha, Affinity form) {
  const char* op = "edge_affinity";
  Graph::OpScope scope(g, op);
  const loss_detail::Dims d = loss_detail::dims4(E, op, "edge map");
  if (d.c != 1) fail(op, "edge map " + describe(E) + " must be [N,1,H,W]");
  if (!std::isfinite(alpha) || (form == Affinity::Exp && alpha < 0.0f))
    fail(op, "alpha must be finite and >= 0, got " + std::to_string(alpha));
  if (form != Affinity::Exp && form != Affinity::OneMinus) fail(op, "unknown affinity form");
  const bool texel = texel_inputs(g.ctx(), {E});
  const Kernel& k =
      io_kernel(g.ctx(), "edge_affinity", 2, texel, {0}, EdgeAffinitySpec{.form = form, .vec = d.w % 4 == 0});
  Tensor kappa = g.alloc(Shape{int64_t(d.n), 2, int64_t(d.h), int64_t(d.w)}, "edge_affinity(" + E.name() + ")");
  const EdgeAffinityPush push{d.n, d.h, d.w, alpha};
  const auto groups = loss_detail::run_grid(g, d.n, d.h, d.w, op);
  g.rec().dispatch(op, k, {io_input(E, texel), {kappa, Access::Write}}, push, groups,
                   {6.0 * double(d.numel()), double(E.bytes() + kappa.bytes())});
  if (g.needs_grad({E})) {
    g.record_backward(op, {kappa}, [=](Graph& gg) {
      GradTarget dt = gg.grad_target(E);
      const Tensor dk = gg.grad(kappa);
      const bool tb = texel_inputs(gg.ctx(), {E, kappa, dk});
      const Kernel& kb = io_kernel(gg.ctx(), "edge_affinity_bwd", 4, tb, {0, 1, 2}, EdgeAffinityBwdSpec{.form = form});
      const EdgeAffinityBwdPush bp{d.n, d.h, d.w, alpha, dt.accumulate};
      gg.rec().dispatch(std::string(op) + "_bwd", kb,
                        {io_input(E, tb), io_input(kappa, tb), io_input(dk, tb), {dt.grad, grad_access(dt)}},
                        bp, groups, {12.0 * double(d.numel()), double(E.bytes() * 2 + kappa.bytes() * 2)});
    });
  }
  return kappa;
}

Tensor motion_smoothness(Graph& g, const Tensor& M, const Tensor& kappa, const Tensor& S) {
  loss_detail::dims4(S, "motion_smoothness", "mask");  // an undefined mask is an error here, not "no mask"
  return pair_smoothness(g, M, kappa, &S, true, "motion_smoothness");
}

Tensor normal_smoothness(Graph& g, const Tensor& normals, const Tensor& kappa) {
  return pair_smoothness(g, normals, kappa, nullptr, false, "normal_smoothness");
}

}  // namespace epc::hmp
