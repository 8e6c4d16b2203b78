#pragma once
// Geometry of view synthesis and of the holistic 3D motion parser (paper sec. 3, eq. 1-2):
// back-projection, SE(3) from 6-DoF pose, projective warp, rigid flow, 3-D scene flow and
// inverse warping. Tensor conventions: docs/kernels.md (depth [N,1,H,W], intrinsics [N,4] =
// (fx, fy, cx, cy), pose [N,6] = (tx, ty, tz, rx, ry, rz), SE(3) [N,4,4] row-major T_t->s
// with X_s = R X_t + t, flow and pixel coordinates [N,2,H,W], pixel centres at integers).
//
// Intrinsics receive no gradient (they are calibration constants). Their values are device
// data, so the host cannot check them; in the kernels a batch element whose intrinsics are
// degenerate (fx == 0, fy == 0 or any entry non-finite) gives NaN 3-D outputs (backproject,
// scene_flow_3d), kInvalidCoord pixel coordinates (project, reproject, rigid_flow: flow =
// kInvalidCoord - p), and zero gradients.
#include <array>
#include <cstdint>

#include "engine/graph.hpp"

namespace epc::hmp {

// project() divides by max(Z_s, kMinProjectDepth): points closer than 1 mm to the source
// camera's image plane, or behind it, project as if at Z_s = 1e-3, i.e. far outside the image
// unless |X_s|, |Y_s| are below ~1e-3 |cx / fx| (such a point behind the camera can land inside
// the image, as in SfMLearner; it is not flagged). The clamp passes no gradient to Z_s there;
// the gradients for X_s, Y_s are those of u = fx X_s / 1e-3 + cx (large, but bilinear
// sampling passes zero coordinate gradient far outside the image).
constexpr float kMinProjectDepth = 1e-3f;
// Pixel coordinate of a pixel without a defined projection (non-finite point, pose, or
// intermediate; degenerate intrinsics): far outside any image, so bilinear sampling with zero
// padding reads 0 and reports it invalid; exactly representable, and kInvalidCoord - x is
// exact for integer x < 2^23, so p + rigid_flow(p) gives the sentinel back.
constexpr float kInvalidCoord = -1.0e5f;

// phi(p | D) = D(p) K^-1 h(p), h(p) = (x, y, 1): depth [N,1,H,W], intrinsics [N,4] ->
// points [N,3,H,W]. Gradient for depth.
Tensor backproject(Graph& g, const Tensor& depth, const Tensor& intrinsics);

// SfMLearner's pose_vec2mat (Zhou et al. 2017, tinghuiz/SfMLearner utils.py): pose [N,6] ->
// T [N,4,4] = [R t; 0 0 0 1], t = (tx, ty, tz), R = euler2mat(rz, ry, rx) = Rx(rx) Ry(ry) Rz(rz)
// (`tf.matmul(tf.matmul(xmat, ymat), zmat)`), every angle clipped to [-pi, pi] first, with
//   Rx = [1 0 0; 0 c -s; 0 s c], Ry = [c 0 s; 0 1 0; -s 0 c], Rz = [c -s 0; s c 0; 0 0 1].
// Gradient for pose (analytic dR/d angle; zero for an angle outside [-pi, pi], as the clip's).
// A NaN angle gives NaN rotation entries in T (and so kInvalidCoord coordinates in project())
// and a zero gradient for that batch element's pose.
Tensor pose_vec2mat(Graph& g, const Tensor& pose6);

// p_s = pi(K (R X + t)): points [N,3,H,W] (target camera frame), T [N,4,4], intrinsics [N,4]
// -> source-view pixel coordinates [N,2,H,W]: u = fx X_s / z + cx, v = fy Y_s / z + cy with
// z = max(Z_s, kMinProjectDepth). kInvalidCoord where X_s, Y_s, Z_s, u or v is not finite.
// Gradients for points and T (rows 0..2; the bottom row of T is not used and gets zero).
Tensor project(Graph& g, const Tensor& points, const Tensor& transform, const Tensor& intrinsics);

// project(backproject(depth, K), T, K), fused into one kernel: the source-view pixel
// coordinates of every target pixel (what inverse_warp samples at). Gradients for depth, T.
Tensor reproject(Graph& g, const Tensor& depth, const Tensor& transform, const Tensor& intrinsics);

// Rigid flow F(p) = reproject(depth, T, K)(p) - p, [N,2,H,W]; fused. Gradients for depth, T.
// Where the projection is undefined, F = kInvalidCoord - p.
Tensor rigid_flow(Graph& g, const Tensor& depth, const Tensor& transform, const Tensor& intrinsics);

// 3-D flow of eq. 2: M(p) = phi(p + F(p) | D_s(p + F(p))) - phi(p | D_t(p)), [N,3,H,W].
// depth_t [N,1,H,W], flow F_t->s [N,2,H,W], depth_s_warped = D_s bilinearly sampled at p + F
// [N,1,H,W] (done elsewhere), intrinsics [N,4]. Gradients for depth_t, flow, depth_s_warped.
Tensor scene_flow_3d(Graph& g, const Tensor& depth_t, const Tensor& flow, const Tensor& depth_s_warped,
                     const Tensor& intrinsics);

// View synthesis: I^_t(p) = I_s(reproject(D_t, T_t->s, K)(p)), bilinear, zero padding
// (ops::grid_sample of engine/ops/warp.hpp). image_s [N,C,H,W], depth_t [N,1,H,W] (same N, H,
// W), T [N,4,4], intrinsics [N,4] -> [N,C,H,W]. When valid is given it receives [N,1,H,W]
// (no gradient): 1 where the sample's support lies inside I_s (0 <= x <= W-1, 0 <= y <= H-1),
// 0 elsewhere, including every pixel whose projection is undefined (kInvalidCoord: reads 0).
// Gradients for image_s, depth_t and T.
Tensor inverse_warp(Graph& g, const Tensor& image_s, const Tensor& depth_t, const Tensor& transform,
                    const Tensor& intrinsics, Tensor* valid = nullptr);

namespace detail {

// Work split of the per-pixel geometry kernels (shaders/common/geometry.glsl): every
// invocation owns kGroups groups of 4 consecutive pixels of one plane (GROUPS, their
// constant_id 0).
constexpr uint32_t kGroups = 4;
constexpr uint32_t kPixelsPerInvocation = 4 * kGroups;

// Invocations per [H*W] plane.
inline uint32_t chunks(int64_t hw) { return uint32_t((hw + kPixelsPerInvocation - 1) / kPixelsPerInvocation); }

// The push constants of the per-pixel kernels: `Push` of backproject.comp, scene_flow.comp,
// visibility.comp and common/geometry_project.glsl (forward), chunks(hw) invocations per plane.
struct PixelPush { uint32_t n, w, hw, chunks; };
static_assert(sizeof(PixelPush) == 16);
// `Push` of backproject_bwd_depth.comp, scene_flow_bwd.comp, common/geometry_project.glsl
// (backward).
struct PixelBwdPush { uint32_t n, w, hw, chunks, accumulate; };
static_assert(sizeof(PixelBwdPush) == 20);

// The backward pass of rigid_flow / reproject alone (for benchmarks): writes d_depth and / or
// d_transform (null: not wanted) from d_flow [N,2,H,W].
void rigid_flow_backward(Graph& g, const Tensor& depth, const Tensor& transform, const Tensor& intrinsics,
                         const Tensor& d_flow, const Tensor* d_depth, const Tensor* d_transform);

// Argument checks shared by the hmp ops (with ops::detail::require_defined of
// engine/ops/op_common.hpp); each throws an Error naming the op, the argument's role and
// name, and the shapes involved.
// t is defined and [N, channels, H, W].
void check_image(const char* op, const char* role, const Tensor& t, int64_t channels);
// a and b have the same N, H and W.
void check_same_nhw(const char* op, const char* role_a, const Tensor& a, const char* role_b, const Tensor& b);
// intrinsics is [N, 4], N of ref.
void check_intrinsics(const char* op, const Tensor& intrinsics, const Tensor& ref, const char* ref_role);
// transform is [N, 4, 4], N of ref.
void check_transform(const char* op, const Tensor& transform, const Tensor& ref, const char* ref_role);

}  // namespace detail
}  // namespace epc::hmp
