// normals_from_depth, depth_normal_smoothness and dne_losses. Formulas in hmp/normals.hpp,
// shaders/common/loss_normals.glsl, shaders/common/loss_depth_normal.glsl; docs/losses.md.
#include "hmp/normals.hpp"

#include <cmath>

#include "engine/context.hpp"
#include "engine/kernel.hpp"
#include "engine/ops/op_common.hpp"
#include "engine/ops/reduce.hpp"
#include "engine/ops/tensor_io.hpp"
#include "hmp/geometry.hpp"
#include "hmp/losses.hpp"
#include "hmp/smoothness.hpp"

namespace epc::hmp {
namespace {

using detail::check_intrinsics;
using loss_detail::fail;
using ops::detail::io_input;
using ops::detail::io_kernel;
using ops::detail::texel_inputs;
using ops::detail::describe;

Access grad_access(const GradTarget& t) { return t.accumulate ? Access::ReadWrite : Access::Write; }

struct DepthNormalBwdSpec {  // shaders/depth_normal_bwd.comp
  uint32_t wrt = 0;  // WRT: 0 depth, 1 normals, 2 kappa
  std::vector<uint32_t> constants() const { return spec_words(wrt); }
};
struct PlanesPush { uint32_t N, H, W; };  // P of normals.comp and depth_normal.comp
static_assert(sizeof(PlanesPush) == 12);
struct PlanesBwdPush { uint32_t N, H, W, accumulate; };  // P of normals_bwd.comp and depth_normal_bwd.comp
static_assert(sizeof(PlanesBwdPush) == 16);

}  // namespace

Tensor normals_from_depth(Graph& g, const Tensor& depth, const Tensor& K) {
  const char* op = "normals_from_depth";
  Graph::OpScope scope(g, op);
  const loss_detail::Dims d = loss_detail::dims4(depth, op, "depth");
  if (d.c != 1) fail(op, "depth " + describe(depth) + " must be [N,1,H,W]");
  if (d.h < 2 || d.w < 2) fail(op, "depth " + describe(depth) + ": H and W must be at least 2");
  check_intrinsics(op, K, depth, "depth");
  ops::detail::u32(int64_t(d.numel()) * 3, op);
  const bool texel = texel_inputs(g.ctx(), {depth});
  const Kernel& k = io_kernel(g.ctx(), "normals", 4, texel, {0});
  Tensor normals = g.alloc(Shape{int64_t(d.n), 3, int64_t(d.h), int64_t(d.w)}, "normals(" + depth.name() + ")");
  Tensor invlen = g.alloc(depth.shape(), "normals.inverse_length");
  const PlanesPush push{d.n, d.h, d.w};
  const auto groups = loss_detail::pixel_grid(g, d.n, d.h, d.w, op);
  g.rec().dispatch(op, k, {io_input(depth, texel), {K, Access::Read}, {normals, Access::Write}, {invlen, Access::Write}},
                   push, groups, {150.0 * double(d.numel()), double(depth.bytes() * 2 + normals.bytes())});
  if (g.needs_grad({depth})) {
    g.record_backward(op, {normals}, [=](Graph& gg) {
      GradTarget dt = gg.grad_target(depth);
      const PlanesBwdPush bp{d.n, d.h, d.w, dt.accumulate};
      const Tensor gn = gg.grad(normals);
      const bool tb = texel_inputs(gg.ctx(), {depth, normals, invlen, gn});
      const Kernel& kb = io_kernel(gg.ctx(), "normals_bwd", 6, tb, {0, 2, 3, 4});
      gg.rec().dispatch(std::string(op) + "_bwd", kb,
                        {io_input(depth, tb), {K, Access::Read}, io_input(normals, tb), io_input(invlen, tb),
                         io_input(gn, tb),
                         {dt.grad, grad_access(dt)}},
                        bp, groups, {400.0 * double(d.numel()), double(depth.bytes() * 3 + normals.bytes() * 2)});
    });
  }
  return normals;
}

Tensor depth_normal_smoothness(Graph& g, const Tensor& depth, const Tensor& normals, const Tensor& K,
                               const Tensor& kappa) {
  const char* op = "depth_normal_smoothness";
  Graph::OpScope scope(g, op);
  const loss_detail::Dims d = loss_detail::dims4(depth, op, "depth");
  if (d.c != 1) fail(op, "depth " + describe(depth) + " must be [N,1,H,W]");
  const loss_detail::Dims dn = loss_detail::dims4(normals, op, "normals");
  if (dn.n != d.n || dn.c != 3 || dn.h != d.h || dn.w != d.w)
    fail(op, "normals " + describe(normals) + " must be [N,3,H,W] for depth " + describe(depth));
  const loss_detail::Dims dk = loss_detail::dims4(kappa, op, "kappa");
  if (dk.n != d.n || dk.c != 2 || dk.h != d.h || dk.w != d.w)
    fail(op, "kappa " + describe(kappa) + " must be [N,2,H,W] for depth " + describe(depth));
  check_intrinsics(op, K, depth, "depth");
  const bool texel = texel_inputs(g.ctx(), {depth, normals, kappa});
  const Kernel& k = io_kernel(g.ctx(), "depth_normal", 5, texel, {0, 1, 3});
  Tensor out = g.alloc(depth.shape(), "depth_normal_smoothness(" + depth.name() + ")");
  const PlanesPush push{d.n, d.h, d.w};
  const auto groups = loss_detail::pixel_grid(g, d.n, d.h, d.w, op);
  g.rec().dispatch(op, k,
                   {io_input(depth, texel), io_input(normals, texel), {K, Access::Read}, io_input(kappa, texel),
                    {out, Access::Write}},
                   push, groups, {80.0 * double(d.numel()), double(depth.bytes() * 2 + normals.bytes() + kappa.bytes())});
  if (g.needs_grad({depth, normals, kappa})) {
    g.record_backward(op, {out}, [=](Graph& gg) {
      const Tensor gy = gg.grad(out);
      const Tensor* targets[3] = {&depth, &normals, &kappa};
      for (uint32_t wrt = 0; wrt < 3; ++wrt) {
        const Tensor& t = *targets[wrt];
        if (!t.requires_grad()) continue;
        GradTarget dt = gg.grad_target(t);
        const bool tb = texel_inputs(gg.ctx(), {depth, normals, kappa, gy});
        const Kernel& kb = io_kernel(gg.ctx(), "depth_normal_bwd", 6, tb, {0, 1, 3, 4}, DepthNormalBwdSpec{.wrt = wrt});
        const PlanesBwdPush bp{d.n, d.h, d.w, dt.accumulate};
        static const char* names[3] = {"_bwd_depth", "_bwd_normals", "_bwd_kappa"};
        gg.rec().dispatch(std::string(op) + names[wrt], kb,
                          {io_input(depth, tb), io_input(normals, tb), {K, Access::Read}, io_input(kappa, tb),
                           io_input(gy, tb),
                           {dt.grad, grad_access(dt)}},
                          bp, groups,
                          {150.0 * double(d.numel()),
                           double(depth.bytes() * 2 + normals.bytes() * 2 + kappa.bytes() + t.bytes())});
      }
    });
  }
  return out;
}

DneTerms dne_losses(Graph& g, const Tensor& depth, const Tensor& K, const Tensor& E, float alpha) {
  // Check everything first, so that a rejected call records none of the five ops.
  const char* op = "dne_losses";
  const loss_detail::Dims d = loss_detail::dims4(depth, op, "depth");
  const loss_detail::Dims de = loss_detail::dims4(E, op, "edge map");
  if (d.c != 1 || de.c != 1 || de.n != d.n || de.h != d.h || de.w != d.w)
    fail(op, "depth " + describe(depth) + " and edge map " + describe(E) + " must both be [N,1,H,W]");
  if (d.h < 2 || d.w < 2) fail(op, "depth " + describe(depth) + ": H and W must be at least 2");
  check_intrinsics(op, K, depth, "depth");
  if (!(alpha >= 0.0f) || !std::isfinite(alpha)) fail(op, "alpha must be finite and >= 0, got " + std::to_string(alpha));
  DneTerms t;
  t.kappa = edge_affinity(g, E, alpha);
  t.normals = normals_from_depth(g, depth, K);
  t.depth = ops::mean(g, depth_normal_smoothness(g, depth, t.normals, K, t.kappa));
  t.normal = ops::mean(g, normal_smoothness(g, t.normals, t.kappa));
  t.edge = ops::mean(g, neg_log_one_minus(g, E));
  return t;
}

}  // namespace epc::hmp
