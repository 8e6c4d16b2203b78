#include "hmp/geometry.hpp"

#include <string>

#include "engine/context.hpp"
#include "engine/kernel.hpp"
#include "engine/ops/op_common.hpp"

namespace epc::hmp {
namespace {

using detail::kGroups;
using detail::PixelBwdPush;
using detail::PixelPush;
using ops::detail::grid;
using ops::detail::require_defined;
using ops::detail::u32;

// backproject.comp, backproject_bwd_depth.comp and scene_flow.comp: GROUPS only.
struct GeoSpec {
  std::vector<uint32_t> constants() const { return spec_words(kGroups); }
};
// project.comp and rigid_flow.comp (common/geometry_project.glsl, forward).
struct ProjectSpec {
  bool flow = false;  // FLOW: write p_s - p (rigid flow) instead of p_s
  std::vector<uint32_t> constants() const { return spec_words(kGroups, flow); }
};
// project_bwd.comp and rigid_flow_bwd.comp (common/geometry_project.glsl, backward).
struct ProjectBwdSpec {
  bool want_src = true, want_t = true;  // WANT_SRC, WANT_T: which gradients to write
  std::vector<uint32_t> constants() const { return spec_words(kGroups, want_src, want_t); }
};
struct SceneFlowBwdSpec {  // scene_flow_bwd.comp
  bool want_dt = true, want_f = true, want_ds = true;  // WANT_DT, WANT_F, WANT_DS
  std::vector<uint32_t> constants() const { return spec_words(kGroups, want_dt, want_f, want_ds); }
};
// Bits of scene_flow_bwd.comp's accumulate: add into d depth_t, d flow, d depth_s_warped.
constexpr uint32_t kAccDepthT = 1, kAccFlow = 2, kAccDepthS = 4;

struct ReducePush { uint32_t n, parts, outs, seg, final_level, accumulate; };  // Push of project_bwd_reduce.comp
static_assert(sizeof(ReducePush) == 24);
struct PosePush { uint32_t n; };  // Push of pose_vec2mat.comp
static_assert(sizeof(PosePush) == 4);
struct PoseBwdPush { uint32_t n, accumulate; };  // Push of pose_vec2mat_bwd_pose.comp
static_assert(sizeof(PoseBwdPush) == 8);

PixelPush pixel_push(const Shape& image, const char* op) {
  const int64_t hw = image[2] * image[3];
  u32(image[0] * 3 * hw, op);  // the largest per-pixel tensor of the op ([N,3,H,W]) indexes in 32 bits
  return {uint32_t(image[0]), uint32_t(image[3]), uint32_t(hw), detail::chunks(hw)};
}

std::array<uint32_t, 3> pixel_grid(const PixelPush& p) { return grid(int64_t(p.n) * p.chunks); }

Access out_access(const GradTarget& t) { return t.accumulate ? Access::ReadWrite : Access::Write; }

// Sums the [N, parts, 12] partial transform gradients into dT [N,4,4] in a fixed order, by
// levels of kSeg partial rows (one level for up to 64 * 16 = 1024 pixels, two up to 65536...).
void reduce_transform_grad(Graph& gg, const std::string& op, Tensor part, int64_t n, uint32_t parts,
                           const GradTarget& dT) {
  constexpr uint32_t kSeg = 64;
  const Kernel& k = gg.ctx().kernels().get("project_bwd_reduce", 2);
  for (;;) {
    const bool final_level = parts <= kSeg;
    const uint32_t outs = final_level ? 1 : ops::detail::div_up(parts, kSeg);
    const uint32_t kout = final_level ? 16 : 12;
    Tensor out = final_level ? dT.grad : gg.alloc(Shape{n, int64_t(outs), 12}, op + ".dT partial");
    const ReducePush push{uint32_t(n), parts, outs, kSeg, final_level, final_level && dT.accumulate};
    const double elems = double(n) * parts * 12;
    gg.rec().dispatch(op + "_bwd_reduce", k,
                      {{part, Access::Read}, {out, final_level && dT.accumulate ? Access::ReadWrite : Access::Write}},
                      push, grid(int64_t(n) * outs * kout), {elems, 4.0 * (elems + double(n) * outs * kout)});
    if (final_level) return;
    part = out;
    parts = outs;
  }
}

// Backward of project / reproject / rigid_flow: one pass writes the source gradient (points
// or depth) and the transform's partial sums, then the fixed-order reduction. ds / dT null:
// not wanted.
void projection_backward(Graph& gg, const std::string& op, const char* shader, const Tensor& src,
                         const Tensor& transform, const Tensor& intrinsics, const Tensor& dy, const PixelPush& pp,
                         int64_t src_channels, const GradTarget* ds, const GradTarget* dT) {
  const bool want_src = ds != nullptr, want_t = dT != nullptr;
  if (!want_src && !want_t) return;
  Tensor part;
  if (want_t) part = gg.alloc(Shape{int64_t(pp.n), int64_t(pp.chunks), 12}, op + ".dT partial");
  const Kernel& k = gg.ctx().kernels().get(shader, 6, ProjectBwdSpec{.want_src = want_src, .want_t = want_t});
  const bool acc = want_src && ds->accumulate;
  PixelBwdPush push{pp.n, pp.w, pp.hw, pp.chunks, uint32_t(acc)};
  // An unwanted output's binding, which the shader never writes but could (validation counts it
  // as written), holds the wanted output: a tensor this dispatch writes anyway.
  const double pixels = double(pp.n) * pp.hw;
  gg.rec().dispatch(op + "_bwd", k,
                    {{src, Access::Read},
                     {transform, Access::Read},
                     {intrinsics, Access::Read},
                     {dy, Access::Read},
                     want_src ? Binding{ds->grad, out_access(*ds)} : Binding{part, Access::Read},
                     want_t ? Binding{part, Access::Write} : Binding{ds->grad, Access::Read}},
                    push, pixel_grid(pp),
                    {pixels * 60, 4.0 * pixels * (double(src_channels) * (want_src ? 2 + acc : 1) + 2)});
  if (want_t) reduce_transform_grad(gg, op, part, pp.n, pp.chunks, *dT);
}

// The closure of project / reproject / rigid_flow: gradient targets of the inputs that want one.
void record_projection_backward(Graph& g, const std::string& op, const char* shader, const Tensor& src,
                                const Tensor& transform, const Tensor& intrinsics, const Tensor& y, const PixelPush& pp,
                                int64_t src_channels) {
  if (!g.needs_grad({src, transform})) return;
  g.record_backward(op, {y}, [=](Graph& gg) {
    GradTarget ds, dT;
    if (src.requires_grad()) ds = gg.grad_target(src);
    if (transform.requires_grad()) dT = gg.grad_target(transform);
    projection_backward(gg, op, shader, src, transform, intrinsics, gg.grad(y), pp, src_channels,
                        src.requires_grad() ? &ds : nullptr, transform.requires_grad() ? &dT : nullptr);
  });
}

// reproject / rigid_flow: the fused depth -> source coordinates (flow: minus the grid) kernel.
Tensor depth_projection(Graph& g, const char* op, const Tensor& depth, const Tensor& transform,
                        const Tensor& intrinsics, bool flow) {
  Graph::OpScope scope(g, op);
  detail::check_image(op, "depth", depth, 1);
  detail::check_transform(op, transform, depth, "depth");
  detail::check_intrinsics(op, intrinsics, depth, "depth");
  const PixelPush pp = pixel_push(depth.shape(), op);
  const Kernel& k = g.ctx().kernels().get("rigid_flow", 4, ProjectSpec{.flow = flow});
  Tensor y = g.alloc(Shape{depth.shape()[0], 2, depth.shape()[2], depth.shape()[3]},
                     std::string(op) + "(" + depth.name() + ")");
  const double pixels = double(pp.n) * pp.hw;
  g.rec().dispatch(op, k,
                   {{depth, Access::Read}, {transform, Access::Read}, {intrinsics, Access::Read}, {y, Access::Write}},
                   pp, pixel_grid(pp), {pixels * 30, 12.0 * pixels});
  record_projection_backward(g, op, "rigid_flow_bwd", depth, transform, intrinsics, y, pp, 1);
  return y;
}

}  // namespace

namespace detail {

namespace {
std::string describe(const char* role, const Tensor& t) { return std::string(role) + " " + ops::detail::describe(t); }
}  // namespace

void check_image(const char* op, const char* role, const Tensor& t, int64_t channels) {
  require_defined(op, role, t);
  if (t.shape().rank() != 4 || t.shape()[1] != channels)
    throw Error(std::string(op) + ": " + describe(role, t) + " must be [N, " + std::to_string(channels) + ", H, W]");
}

void check_same_nhw(const char* op, const char* role_a, const Tensor& a, const char* role_b, const Tensor& b) {
  const Shape &sa = a.shape(), &sb = b.shape();
  if (sa[0] != sb[0] || sa[2] != sb[2] || sa[3] != sb[3])
    throw Error(std::string(op) + ": " + describe(role_a, a) + " and " + describe(role_b, b) +
                " differ in N, H or W");
}

void check_intrinsics(const char* op, const Tensor& intrinsics, const Tensor& ref, const char* ref_role) {
  require_defined(op, "intrinsics", intrinsics);
  const Shape want{ref.shape()[0], 4};
  if (intrinsics.shape() != want)
    throw Error(std::string(op) + ": " + describe("intrinsics", intrinsics) + " must be " + want.str() +
                " = (fx, fy, cx, cy) per batch element of " + describe(ref_role, ref));
}

void check_transform(const char* op, const Tensor& transform, const Tensor& ref, const char* ref_role) {
  require_defined(op, "transform", transform);
  const Shape want{ref.shape()[0], 4, 4};
  if (transform.shape() != want)
    throw Error(std::string(op) + ": " + describe("transform", transform) + " must be " + want.str() +
                " (SE(3) per batch element of " + describe(ref_role, ref) + ")");
}

void rigid_flow_backward(Graph& g, const Tensor& depth, const Tensor& transform, const Tensor& intrinsics,
                         const Tensor& d_flow, const Tensor* d_depth, const Tensor* d_transform) {
  const char* op = "rigid_flow";
  Graph::OpScope scope(g, op);
  check_image(op, "depth", depth, 1);
  check_transform(op, transform, depth, "depth");
  check_intrinsics(op, intrinsics, depth, "depth");
  check_image(op, "d_flow", d_flow, 2);
  check_same_nhw(op, "d_flow", d_flow, "depth", depth);
  if (d_depth && d_depth->shape() != depth.shape())
    throw Error(std::string(op) + ": d_depth " + d_depth->shape().str() + " must be " + depth.shape().str());
  if (d_transform && d_transform->shape() != transform.shape())
    throw Error(std::string(op) + ": d_transform " + d_transform->shape().str() + " must be " + transform.shape().str());
  const GradTarget ds{d_depth ? *d_depth : Tensor(), false}, dT{d_transform ? *d_transform : Tensor(), false};
  projection_backward(g, op, "rigid_flow_bwd", depth, transform, intrinsics, d_flow, pixel_push(depth.shape(), op), 1,
                      d_depth ? &ds : nullptr, d_transform ? &dT : nullptr);
}

}  // namespace detail

Tensor backproject(Graph& g, const Tensor& depth, const Tensor& intrinsics) {
  const char* op = "backproject";
  Graph::OpScope scope(g, op);
  detail::check_image(op, "depth", depth, 1);
  detail::check_intrinsics(op, intrinsics, depth, "depth");
  const PixelPush pp = pixel_push(depth.shape(), op);
  const Kernel& k = g.ctx().kernels().get("backproject", 3, GeoSpec{});
  Tensor y = g.alloc(Shape{depth.shape()[0], 3, depth.shape()[2], depth.shape()[3]}, "backproject(" + depth.name() + ")");
  const double pixels = double(pp.n) * pp.hw;
  g.rec().dispatch(op, k, {{depth, Access::Read}, {intrinsics, Access::Read}, {y, Access::Write}}, pp, pixel_grid(pp),
                   {pixels * 5, 16.0 * pixels});
  if (g.needs_grad({depth})) {
    g.record_backward(op, {y}, [=](Graph& gg) {
      GradTarget dd = gg.grad_target(depth);
      PixelBwdPush push{pp.n, pp.w, pp.hw, pp.chunks, dd.accumulate};
      const Kernel& bk = gg.ctx().kernels().get("backproject_bwd_depth", 3, GeoSpec{});
      gg.rec().dispatch("backproject_bwd", bk,
                        {{intrinsics, Access::Read}, {gg.grad(y), Access::Read}, {dd.grad, out_access(dd)}}, push,
                        pixel_grid(pp), {pixels * 7, (16.0 + 4.0 * dd.accumulate) * pixels});
    });
  }
  return y;
}

Tensor pose_vec2mat(Graph& g, const Tensor& pose6) {
  const char* op = "pose_vec2mat";
  Graph::OpScope scope(g, op);
  require_defined(op, "pose", pose6);
  if (pose6.shape().rank() != 2 || pose6.shape()[1] != 6)
    throw Error(std::string(op) + ": pose '" + pose6.name() + "' " + pose6.shape().str() +
                " must be [N, 6] = (tx, ty, tz, rx, ry, rz)");
  const int64_t n = pose6.shape()[0];
  u32(n * 16, op);
  const Kernel& k = g.ctx().kernels().get("pose_vec2mat", 2);
  Tensor y = g.alloc(Shape{n, 4, 4}, "pose_vec2mat(" + pose6.name() + ")");
  const PosePush push{uint32_t(n)};
  g.rec().dispatch(op, k, {{pose6, Access::Read}, {y, Access::Write}}, push, grid(n),
                   {double(n) * 40, double(n) * 4 * (6 + 16)});
  if (g.needs_grad({pose6})) {
    g.record_backward(op, {y}, [=](Graph& gg) {
      GradTarget dp = gg.grad_target(pose6);
      const PoseBwdPush bp{uint32_t(n), dp.accumulate};
      const Kernel& bk = gg.ctx().kernels().get("pose_vec2mat_bwd_pose", 3);
      gg.rec().dispatch("pose_vec2mat_bwd", bk,
                        {{pose6, Access::Read}, {gg.grad(y), Access::Read}, {dp.grad, out_access(dp)}}, bp,
                        grid(n), {double(n) * 120, double(n) * 4 * (6 + 16 + 6)});
    });
  }
  return y;
}

Tensor project(Graph& g, const Tensor& points, const Tensor& transform, const Tensor& intrinsics) {
  const char* op = "project";
  Graph::OpScope scope(g, op);
  detail::check_image(op, "points", points, 3);
  detail::check_transform(op, transform, points, "points");
  detail::check_intrinsics(op, intrinsics, points, "points");
  const PixelPush pp = pixel_push(points.shape(), op);
  const Kernel& k = g.ctx().kernels().get("project", 4, ProjectSpec{.flow = false});
  Tensor y = g.alloc(Shape{points.shape()[0], 2, points.shape()[2], points.shape()[3]}, "project(" + points.name() + ")");
  const double pixels = double(pp.n) * pp.hw;
  g.rec().dispatch(op, k,
                   {{points, Access::Read}, {transform, Access::Read}, {intrinsics, Access::Read}, {y, Access::Write}},
                   pp, pixel_grid(pp), {pixels * 26, 20.0 * pixels});
  record_projection_backward(g, op, "project_bwd", points, transform, intrinsics, y, pp, 3);
  return y;
}

Tensor reproject(Graph& g, const Tensor& depth, const Tensor& transform, const Tensor& intrinsics) {
  return depth_projection(g, "reproject", depth, transform, intrinsics, false);
}

Tensor rigid_flow(Graph& g, const Tensor& depth, const Tensor& transform, const Tensor& intrinsics) {
  return depth_projection(g, "rigid_flow", depth, transform, intrinsics, true);
}

Tensor scene_flow_3d(Graph& g, const Tensor& depth_t, const Tensor& flow, const Tensor& depth_s_warped,
                     const Tensor& intrinsics) {
  const char* op = "scene_flow_3d";
  Graph::OpScope scope(g, op);
  detail::check_image(op, "depth_t", depth_t, 1);
  detail::check_image(op, "flow", flow, 2);
  detail::check_image(op, "depth_s_warped", depth_s_warped, 1);
  detail::check_same_nhw(op, "flow", flow, "depth_t", depth_t);
  detail::check_same_nhw(op, "depth_s_warped", depth_s_warped, "depth_t", depth_t);
  detail::check_intrinsics(op, intrinsics, depth_t, "depth_t");
  const PixelPush pp = pixel_push(depth_t.shape(), op);
  const Kernel& k = g.ctx().kernels().get("scene_flow", 5, GeoSpec{});
  Tensor y = g.alloc(Shape{depth_t.shape()[0], 3, depth_t.shape()[2], depth_t.shape()[3]},
                     "scene_flow_3d(" + depth_t.name() + ", " + flow.name() + ", " + depth_s_warped.name() + ")");
  const double pixels = double(pp.n) * pp.hw;
  g.rec().dispatch(op, k,
                   {{depth_t, Access::Read},
                    {flow, Access::Read},
                    {depth_s_warped, Access::Read},
                    {intrinsics, Access::Read},
                    {y, Access::Write}},
                   pp, pixel_grid(pp), {pixels * 12, 28.0 * pixels});
  if (g.needs_grad({depth_t, flow, depth_s_warped})) {
    g.record_backward(op, {y}, [=](Graph& gg) {
      const bool want_dt = depth_t.requires_grad(), want_f = flow.requires_grad(),
                 want_ds = depth_s_warped.requires_grad();
      const Tensor dy = gg.grad(y);
      GradTarget gdt, gf, gds;
      if (want_dt) gdt = gg.grad_target(depth_t);
      if (want_f) gf = gg.grad_target(flow);
      if (want_ds) gds = gg.grad_target(depth_s_warped);
      const uint32_t accumulate = (want_dt && gdt.accumulate ? kAccDepthT : 0) |
                                  (want_f && gf.accumulate ? kAccFlow : 0) | (want_ds && gds.accumulate ? kAccDepthS : 0);
      const PixelBwdPush push{pp.n, pp.w, pp.hw, pp.chunks, accumulate};
      const Kernel& bk = gg.ctx().kernels().get(
          "scene_flow_bwd", 7, SceneFlowBwdSpec{.want_dt = want_dt, .want_f = want_f, .want_ds = want_ds});
      // An unwanted output's binding, which the shader never writes but could (validation counts
      // it as written), holds a wanted output: a tensor this dispatch writes anyway.
      const Tensor written = want_dt ? gdt.grad : want_f ? gf.grad : gds.grad;
      auto out = [&](bool want, const GradTarget& t) {
        return want ? Binding{t.grad, out_access(t)} : Binding{written, Access::Read};
      };
      gg.rec().dispatch("scene_flow_3d_bwd", bk,
                        {{flow, Access::Read},
                         {depth_s_warped, Access::Read},
                         {intrinsics, Access::Read},
                         {dy, Access::Read},
                         out(want_dt, gdt),
                         out(want_f, gf),
                         out(want_ds, gds)},
                        push, pixel_grid(pp),
                        {pixels * 16, 4.0 * pixels * (3 + 1 + 2 * want_ds + 1 + want_dt + 2 * want_f + want_ds)});
    });
  }
  return y;
}

}  // namespace epc::hmp
